<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="TimeEvent" guid="{6c7a1b62-2f0e-4c3a-9b8e-bb0a11ce0003}" description="rtcosim test FMU: time events, step events, termination (Model Exchange)" generationTool="rtcosim tests/fmus (hand-written C)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="TimeEvent" canNotUseMemoryManagementFunctions="true"/>
  <LogCategories>
    <Category name="logStatusError" description="messages with status error"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous">
      <Real/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="u" valueReference="1" description="slope" causality="input" variability="continuous">
      <Real start="1"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="x" valueReference="2" description="x' = u before t_switch, -u after" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="der(x)" valueReference="3" description="dx/dt" causality="local" variability="continuous" initial="calculated">
      <Real derivative="3"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="t_switch" valueReference="4" description="time of the slope's sign change (a time event)" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.35"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="t_stop" valueReference="5" description="time at which the FMU ends the simulation" causality="parameter" variability="fixed" initial="exact">
      <Real start="1e+300"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="step_event_at" valueReference="6" description="first completed integrator step at or after it asks for event mode" causality="parameter" variability="fixed" initial="exact">
      <Real start="1e+300"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="switched" valueReference="7" description="1 from t_switch on" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="step_events" valueReference="8" description="step events handled" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
    </Outputs>
    <Derivatives>
      <Unknown index="4"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

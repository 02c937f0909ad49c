<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="BouncingBall" guid="{6c7a1b62-2f0e-4c3a-9b8e-bb0a11ce0001}" description="rtcosim test FMU: a bouncing ball (Model Exchange, state events)" generationTool="rtcosim tests/fmus (hand-written C)" variableNamingConvention="structured" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="BouncingBall" canNotUseMemoryManagementFunctions="true"/>
  <LogCategories>
    <Category name="logStatusError" description="messages with status error"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous">
      <Real/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="h" valueReference="1" description="height [m], h0 at the start" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="der(h)" valueReference="2" description="dh/dt" causality="local" variability="continuous" initial="calculated">
      <Real derivative="2"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="v" valueReference="3" description="velocity [m/s], 0 at the start" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="der(v)" valueReference="4" description="dv/dt = -g" causality="local" variability="continuous" initial="calculated">
      <Real derivative="4"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="g" valueReference="5" description="gravity [m/s2]" causality="parameter" variability="fixed" initial="exact">
      <Real start="9.81"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="e" valueReference="6" description="coefficient of restitution" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.7"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="h0" valueReference="7" description="initial height [m]" causality="parameter" variability="fixed" initial="exact">
      <Real start="1"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="t_impact" valueReference="8" description="time of the last impact (0 before the first)" causality="output" variability="discrete" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="impacts" valueReference="9" description="number of impacts" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2"/>
      <Unknown index="4"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
    </Outputs>
    <Derivatives>
      <Unknown index="3"/>
      <Unknown index="5"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="TimeEvent3" instantiationToken="{6c7a1b62-2f0e-4c3a-9b8e-bb0a11ce0023}" description="rtcosim test FMU: time events, step events, termination (FMI 3.0 Model Exchange)" generationTool="rtcosim tests/fmus (hand-written C)" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="TimeEvent3" canGetAndSetFMUState="false"/>
  <LogCategories>
    <Category name="logStatusError" description="messages with status error"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" description="simulation time"/>
    <Float64 name="u" valueReference="1" causality="input" variability="continuous" start="1" description="slope"/>
    <Float64 name="x" valueReference="2" causality="output" variability="continuous" initial="calculated" description="x' = u before t_switch, -u after"/>
    <Float64 name="der(x)" valueReference="3" causality="local" variability="continuous" initial="calculated" derivative="2" description="dx/dt"/>
    <Float64 name="t_switch" valueReference="4" causality="parameter" variability="fixed" start="0.35" description="time of the slope's sign change"/>
    <Float64 name="t_stop" valueReference="5" causality="parameter" variability="fixed" start="1e300" description="time at which the FMU ends the simulation"/>
    <Float64 name="step_event_at" valueReference="6" causality="parameter" variability="fixed" start="1e300" description="first completed integrator step at or after it asks for event mode"/>
    <Int32 name="switched" valueReference="7" causality="output" variability="discrete" initial="calculated" description="1 from t_switch on"/>
    <Int32 name="step_events" valueReference="8" causality="output" variability="discrete" initial="calculated" description="step events handled"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2"/>
    <Output valueReference="7"/>
    <Output valueReference="8"/>
    <ContinuousStateDerivative valueReference="3"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
  </ModelStructure>
</fmiModelDescription>

<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="BouncingBall3" instantiationToken="{6c7a1b62-2f0e-4c3a-9b8e-bb0a11ce0013}" description="rtcosim test FMU: a bouncing ball (FMI 3.0 Model Exchange, state events)" generationTool="rtcosim tests/fmus (hand-written C)" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="BouncingBall3" canGetAndSetFMUState="false"/>
  <LogCategories>
    <Category name="logStatusError" description="messages with status error"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" description="simulation time"/>
    <Float64 name="h" valueReference="1" causality="output" variability="continuous" initial="calculated" description="height [m], h0 at the start"/>
    <Float64 name="der(h)" valueReference="2" causality="local" variability="continuous" initial="calculated" derivative="1" description="dh/dt"/>
    <Float64 name="v" valueReference="3" causality="output" variability="continuous" initial="calculated" description="velocity [m/s]"/>
    <Float64 name="der(v)" valueReference="4" causality="local" variability="continuous" initial="calculated" derivative="3" description="dv/dt = -g"/>
    <Float64 name="g" valueReference="5" causality="parameter" variability="fixed" start="9.81" description="gravity [m/s2]"/>
    <Float64 name="e" valueReference="6" causality="parameter" variability="tunable" start="0.7" description="coefficient of restitution"/>
    <Float64 name="h0" valueReference="7" causality="parameter" variability="fixed" start="1" description="initial height [m]"/>
    <Float64 name="t_impact" valueReference="8" causality="output" variability="discrete" initial="calculated" description="time of the last impact"/>
    <Int32 name="impacts" valueReference="9" causality="output" variability="discrete" initial="calculated" description="number of impacts"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <Output valueReference="3"/>
    <Output valueReference="8"/>
    <Output valueReference="9"/>
    <ContinuousStateDerivative valueReference="2"/>
    <ContinuousStateDerivative valueReference="4"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
    <EventIndicator valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>

<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="VanDerPol" guid="{6c7a1b62-2f0e-4c3a-9b8e-bb0a11ce0002}" description="rtcosim test FMU: Van der Pol oscillator (Model Exchange)" generationTool="rtcosim tests/fmus (hand-written C)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="VanDerPol" canNotUseMemoryManagementFunctions="true"/>
  <LogCategories>
    <Category name="logStatusError" description="messages with status error"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous">
      <Real/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="x0" valueReference="1" description="position" causality="output" variability="continuous" initial="exact">
      <Real start="2"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="der(x0)" valueReference="2" description="dx0/dt" causality="local" variability="continuous" initial="calculated">
      <Real derivative="2"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="x1" valueReference="3" description="velocity" causality="output" variability="continuous" initial="exact">
      <Real start="0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="der(x1)" valueReference="4" description="dx1/dt" causality="local" variability="continuous" initial="calculated">
      <Real derivative="4"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="mu" valueReference="5" description="damping" causality="parameter" variability="fixed" initial="exact">
      <Real start="1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2"/>
      <Unknown index="4"/>
    </Outputs>
    <Derivatives>
      <Unknown index="3"/>
      <Unknown index="5"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

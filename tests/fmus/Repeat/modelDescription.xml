<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Repeat" guid="{5b0f3d6e-3c1a-4f0e-9a51-7d2c8e6b4a10}" description="rtcosim test FMU: out = text repeated n times" generationTool="rtcosim tests/fmus (hand-written C)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Repeat" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <LogCategories>
    <Category name="logEvents" description="life-cycle messages (debug logging)"/>
    <Category name="logStatusWarning" description="messages with status warning"/>
    <Category name="logStatusDiscard" description="messages with status discard"/>
    <Category name="logStatusError" description="messages with status error"/>
    <Category name="logStatusFatal" description="messages with status fatal"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous">
      <Real/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="text" valueReference="1" description="the text to repeat" causality="input" variability="discrete">
      <String start="ab"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="n" valueReference="2" description="how many times" causality="input" variability="discrete">
      <Integer start="1"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="out" valueReference="3" description="text repeated n times" causality="output" variability="discrete">
      <String/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="len" valueReference="4" description="bytes in out" causality="output" variability="discrete">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies="2 3"/>
      <Unknown index="5" dependencies="2 3"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4" dependencies="2 3"/>
      <Unknown index="5" dependencies="2 3"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="MassSpring" guid="{fbee3d10-daad-4420-a46a-b88db6b914e4}" description="rtcosim test FMU: mass-spring-damper m x'' + c x' + k x = u, RK4 in `substeps` internal steps per communication step (a configurable, deterministic cost per step)" generationTool="rtcosim tests/fmus (hand-written C)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="MassSpring" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="life-cycle messages (debug logging)"/>
    <Category name="logStatusWarning" description="messages with status warning"/>
    <Category name="logStatusDiscard" description="messages with status discard"/>
    <Category name="logStatusError" description="messages with status error"/>
    <Category name="logStatusFatal" description="messages with status fatal"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous">
      <Real/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="u" valueReference="1" description="external force on the mass, held over a step" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="m" valueReference="2" description="mass (positive)" causality="parameter" variability="fixed">
      <Real unit="kg" start="1"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="c" valueReference="3" description="damping coefficient" causality="parameter" variability="fixed">
      <Real unit="N.s/m" start="0.4"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="k" valueReference="4" description="spring stiffness" causality="parameter" variability="fixed">
      <Real unit="N/m" start="100"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="x0" valueReference="5" description="initial position" causality="parameter" variability="fixed">
      <Real unit="m" start="1"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="v0" valueReference="6" description="initial velocity" causality="parameter" variability="fixed">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="substeps" valueReference="7" description="RK4 steps per communication step (at least 1): the cost per step" causality="parameter" variability="fixed">
      <Integer start="1"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="x" valueReference="8" description="position" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="v" valueReference="9" description="velocity" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="f" valueReference="10" description="force passed on to the anchor, k x + c v" causality="output" variability="continuous">
      <Real unit="N"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="9" dependencies="6"/>
      <Unknown index="10" dependencies="7"/>
      <Unknown index="11" dependencies="4 5 6 7"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

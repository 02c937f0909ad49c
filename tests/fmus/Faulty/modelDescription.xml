<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Faulty" guid="{26f3e749-7988-49bc-934a-22b84a14a124}" description="rtcosim test FMU: y = u; fails on request (parameter mode) in a doStep starting at t &gt;= fail_at: 1 error, 2 discard, 3 fatal, 4 request termination, 5 segfault, 6 abort, 7 hang; 8 fails initialization; 9 exit(), 10 _exit(); life-cycle faults by FAULTY_LIFECYCLE=call:hang|exit|segfault" generationTool="rtcosim tests/fmus (hand-written C)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Faulty" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <LogCategories>
    <Category name="logEvents" description="life-cycle messages (debug logging)"/>
    <Category name="logStatusWarning" description="messages with status warning"/>
    <Category name="logStatusDiscard" description="messages with status discard"/>
    <Category name="logStatusError" description="messages with status error"/>
    <Category name="logStatusFatal" description="messages with status fatal"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous">
      <Real/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="mode" valueReference="1" description="0 none, 1 error, 2 discard, 3 fatal, 4 terminate, 5 segfault, 6 abort, 7 hang, 8 fail initialization, 9 exit(), 10 _exit()" causality="parameter" variability="tunable">
      <Integer start="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="fail_at" valueReference="2" description="the fault hits the first doStep starting at t &gt;= fail_at" causality="parameter" variability="tunable">
      <Real start="1"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="u" valueReference="3" description="input" causality="input" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="y" valueReference="4" description="= u" causality="output" variability="continuous">
      <Real/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies="4"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" dependencies="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Faulty3" instantiationToken="{1b9b82b7-6363-4f27-8eb2-540a3b0c69c9}" description="rtcosim test FMU: y = u; fails on request (parameter mode) in a doStep starting at t &gt;= fail_at: 1 error, 2 discard, 3 fatal, 4 request termination, 5 segfault, 6 abort, 7 hang; 8 fails initialization" generationTool="rtcosim tests/fmus (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="Faulty3" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false"/>
  <LogCategories>
    <Category name="logEvents" description="life-cycle messages (debug logging)"/>
    <Category name="logStatusWarning" description="messages with status warning"/>
    <Category name="logStatusDiscard" description="messages with status discard"/>
    <Category name="logStatusError" description="messages with status error"/>
    <Category name="logStatusFatal" description="messages with status fatal"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous"/>
    <Int32 name="mode" valueReference="1" description="0 none, 1 error, 2 discard, 3 fatal, 4 terminate, 5 segfault, 6 abort, 7 hang, 8 fail initialization, 9 exit(), 10 _exit()" causality="parameter" variability="tunable" start="0"/>
    <Float64 name="fail_at" valueReference="2" description="the fault hits the first doStep starting at t &gt;= fail_at" causality="parameter" variability="tunable" start="1"/>
    <Float64 name="u" valueReference="3" description="input" causality="input" variability="continuous" start="0"/>
    <Float64 name="y" valueReference="4" description="= u" causality="output" variability="continuous"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4" dependencies="3"/>
    <InitialUnknown valueReference="4" dependencies="3"/>
  </ModelStructure>
</fmiModelDescription>

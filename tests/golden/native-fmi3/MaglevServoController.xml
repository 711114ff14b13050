<?xml version="1.0" encoding="UTF-8"?>
<!-- golden modelDescription, masked and canonical (tests/golden/__init__.py); after an intended change, regenerate it as docs/testing.md says -->
<fmiModelDescription author="mbss developers" description="MBSS servo controller: state feedback + integral of the gap error, set-point input y_ref" fmiVersion="3.0" generationDateAndTime="masked" generationTool="mbss native edition (C99, FMI glue of fmu_src/native)" instantiationToken="masked" license="MIT" modelName="MaglevServoController" variableNamingConvention="structured" version="0.1.0">
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canHandleVariableCommunicationStepSize="true" canReturnEarlyAfterIntermediateUpdate="false" canSerializeFMUState="true" maxOutputDerivativeOrder="0" modelIdentifier="MaglevServoController" needsExecutionTool="false" providesAdjointDerivatives="false" providesDirectionalDerivatives="false" providesEvaluateDiscreteStates="false" providesIntermediateUpdate="false" providesPerElementDependencies="false" />
  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit />
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1" />
    </Unit>
    <Unit name="A">
      <BaseUnit A="1" />
    </Unit>
    <Unit name="H">
      <BaseUnit A="-2" kg="1" m="2" s="-2" />
    </Unit>
    <Unit name="N.m2/A2">
      <BaseUnit A="-2" kg="1" m="3" s="-2" />
    </Unit>
    <Unit name="Ohm">
      <BaseUnit A="-2" kg="1" m="2" s="-3" />
    </Unit>
    <Unit name="V">
      <BaseUnit A="-1" kg="1" m="2" s="-3" />
    </Unit>
    <Unit name="V.s/m">
      <BaseUnit A="-1" kg="1" m="1" s="-2" />
    </Unit>
    <Unit name="V/(m.s)">
      <BaseUnit A="-1" kg="1" m="1" s="-4" />
    </Unit>
    <Unit name="V/A">
      <BaseUnit A="-2" kg="1" m="2" s="-3" />
    </Unit>
    <Unit name="V/m">
      <BaseUnit A="-1" kg="1" m="1" s="-3" />
    </Unit>
    <Unit name="V2.s2/m2">
      <BaseUnit A="-2" kg="2" m="2" s="-4" />
    </Unit>
    <Unit name="V2/(m2.s2)">
      <BaseUnit A="-2" kg="2" m="2" s="-8" />
    </Unit>
    <Unit name="V2/A2">
      <BaseUnit A="-4" kg="2" m="4" s="-6" />
    </Unit>
    <Unit name="V2/m2">
      <BaseUnit A="-2" kg="2" m="2" s="-6" />
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1" />
    </Unit>
    <Unit name="m">
      <BaseUnit m="1" />
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1" />
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2" />
    </Unit>
    <Unit name="s">
      <BaseUnit s="1" />
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Log messages with fmi3Warning status." />
    <Category name="logStatusDiscard" description="Log messages with fmi3Discard status." />
    <Category name="logStatusError" description="Log messages with fmi3Error status." />
    <Category name="logStatusFatal" description="Log messages with fmi3Fatal status." />
    <Category name="logAll" description="Log all messages." />
  </LogCategories>
  <DefaultExperiment startTime="0.0" stepSize="0.001" stopTime="50.0" />
  <ModelVariables>
    <Float64 name="y" valueReference="0" causality="input" description="Measured gap" start="0.06" unit="m" variability="continuous" />
    <Float64 name="v" valueReference="1" causality="input" description="Measured ball velocity" start="0.0" unit="m/s" variability="continuous" />
    <Float64 name="i" valueReference="2" causality="input" description="Measured coil current" start="0.8" unit="A" variability="continuous" />
    <Float64 name="y_ref" valueReference="3" causality="input" description="Gap set point" start="0.06" unit="m" variability="continuous" />
    <Float64 name="e" valueReference="4" causality="output" description="Coil voltage command" unit="V" variability="continuous" />
    <Boolean name="use_lqr" valueReference="5" causality="parameter" description="True: LQR with Q1..Qz, Ru; false: pole placement at p1..p4" start="true" variability="fixed" />
    <Float64 name="Q1" valueReference="6" causality="parameter" description="LQR weight on (y - y_ref)^2" start="10000000.0" unit="V2/m2" variability="fixed" />
    <Float64 name="Q2" valueReference="7" causality="parameter" description="LQR weight on v^2" start="100000.0" unit="V2.s2/m2" variability="fixed" />
    <Float64 name="Q3" valueReference="8" causality="parameter" description="LQR weight on (i - i_r)^2" start="10000.0" unit="V2/A2" variability="fixed" />
    <Float64 name="Qz" valueReference="9" causality="parameter" description="LQR weight on z^2 (z: integral of y - y_ref)" start="100000000.0" unit="V2/(m2.s2)" variability="fixed" />
    <Float64 name="Ru" valueReference="10" causality="parameter" description="LQR input weight on (e - e_r)^2 (must be &gt; 0)" start="1.0" unit="1" variability="fixed" />
    <Float64 name="p1" valueReference="11" causality="parameter" description="Desired closed-loop pole 1 (real; when use_lqr = false)" start="-5.0" unit="1/s" variability="fixed" />
    <Float64 name="p2" valueReference="12" causality="parameter" description="Desired closed-loop pole 2 (real; when use_lqr = false)" start="-10.0" unit="1/s" variability="fixed" />
    <Float64 name="p3" valueReference="13" causality="parameter" description="Desired closed-loop pole 3 (real; when use_lqr = false)" start="-20.0" unit="1/s" variability="fixed" />
    <Float64 name="p4" valueReference="14" causality="parameter" description="Desired closed-loop pole 4 (real; when use_lqr = false)" start="-3.0" unit="1/s" variability="fixed" />
    <Boolean name="consistent_operating_point" valueReference="15" causality="parameter" description="True: linearise at the equilibrium of the start value of y_ref; false: at y_op, i_op, e_op" start="true" variability="fixed" />
    <Float64 name="y_op" valueReference="16" causality="parameter" description="Linearisation gap (consistent_operating_point = false)" start="0.06" unit="m" variability="fixed" />
    <Float64 name="i_op" valueReference="17" causality="parameter" description="Linearisation current (consistent_operating_point = false)" start="0.84" unit="A" variability="fixed" />
    <Float64 name="e_op" valueReference="18" causality="parameter" description="Linearisation voltage (consistent_operating_point = false)" start="8.4" unit="V" variability="fixed" />
    <Float64 name="M" valueReference="19" causality="parameter" description="Ball mass (model of the design and feedforward)" start="0.2" unit="kg" variability="fixed" />
    <Float64 name="K" valueReference="20" causality="parameter" description="Magnet force constant (model)" start="0.01" unit="N.m2/A2" variability="fixed" />
    <Float64 name="R" valueReference="21" causality="parameter" description="Coil resistance (model)" start="10.0" unit="Ohm" variability="fixed" />
    <Float64 name="L" valueReference="22" causality="parameter" description="Coil inductance constant (model)" start="0.5" unit="H" variability="fixed" />
    <Float64 name="g" valueReference="23" causality="parameter" description="Gravitational acceleration (model)" start="9.8" unit="m/s2" variability="fixed" />
    <Boolean name="limit_voltage" valueReference="24" causality="parameter" description="True: clip e to [e_min, e_max] with anti-windup" start="false" variability="fixed" />
    <Float64 name="e_min" valueReference="25" causality="parameter" description="Lower voltage limit (when limit_voltage = true)" start="0.0" unit="V" variability="fixed" />
    <Float64 name="e_max" valueReference="26" causality="parameter" description="Upper voltage limit (when limit_voltage = true)" start="24.0" unit="V" variability="fixed" />
    <Boolean name="anti_windup" valueReference="27" causality="parameter" description="True: the integral stops while e is clipped and the gap error would push it further into the limit; false: it always integrates (windup)" start="true" variability="fixed" />
    <Float64 name="K1" valueReference="28" causality="calculatedParameter" description="Servo gain on y - y_ref (u = K x convention)" initial="calculated" unit="V/m" variability="fixed" />
    <Float64 name="K2" valueReference="29" causality="calculatedParameter" description="Servo gain on v (u = K x convention)" initial="calculated" unit="V.s/m" variability="fixed" />
    <Float64 name="K3" valueReference="30" causality="calculatedParameter" description="Servo gain on i - i_r (u = K x convention)" initial="calculated" unit="V/A" variability="fixed" />
    <Float64 name="Kz" valueReference="31" causality="calculatedParameter" description="Servo gain on the integral z of y - y_ref (u = K x convention)" initial="calculated" unit="V/(m.s)" variability="fixed" />
    <Float64 name="time" valueReference="32" causality="independent" description="Simulation time: the end of the last communication step" unit="s" variability="continuous" />
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4" dependencies="0 1 2 3" dependenciesKind="dependent dependent dependent dependent" />
    <InitialUnknown valueReference="4" />
    <InitialUnknown valueReference="28" />
    <InitialUnknown valueReference="29" />
    <InitialUnknown valueReference="30" />
    <InitialUnknown valueReference="31" />
  </ModelStructure>
</fmiModelDescription>

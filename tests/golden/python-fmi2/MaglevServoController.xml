<?xml version="1.0" encoding="UTF-8"?>
<!-- golden modelDescription, masked and canonical (tests/golden/__init__.py); after an intended change, regenerate it as docs/testing.md says -->
<fmiModelDescription author="mbss developers" description="MBSS servo controller: state feedback + integral of the gap error, set-point input y_ref" fmiVersion="2.0" generationDateAndTime="masked" generationTool="PythonFMU 0.7.0" guid="masked" license="MIT" modelName="MaglevServoController" variableNamingConvention="structured" version="0.1.0">
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" modelIdentifier="MaglevServoController" needsExecutionTool="false" />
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
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Log messages with fmi2Warning status." />
    <Category name="logStatusDiscard" description="Log messages with fmi2Discard status." />
    <Category name="logStatusError" description="Log messages with fmi2Error status." />
    <Category name="logStatusFatal" description="Log messages with fmi2Fatal status." />
    <Category name="logAll" description="Log all messages." />
  </LogCategories>
  <DefaultExperiment startTime="0.0" stepSize="0.001" stopTime="50.0" />
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="input" description="Measured gap" variability="continuous">
      <Real start="0.06" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="1" causality="input" description="Measured ball velocity" variability="continuous">
      <Real start="0.0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="i" valueReference="2" causality="input" description="Measured coil current" variability="continuous">
      <Real start="0.8" unit="A" />
    </ScalarVariable>
    <ScalarVariable name="y_ref" valueReference="3" causality="input" description="Gap set point" variability="continuous">
      <Real start="0.06" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="e" valueReference="4" causality="output" description="Coil voltage command" variability="continuous">
      <Real unit="V" />
    </ScalarVariable>
    <ScalarVariable name="use_lqr" valueReference="5" causality="parameter" description="True: LQR with Q1..Qz, Ru; false: pole placement at p1..p4" variability="fixed">
      <Boolean start="true" />
    </ScalarVariable>
    <ScalarVariable name="Q1" valueReference="6" causality="parameter" description="LQR weight on (y - y_ref)^2" variability="fixed">
      <Real start="10000000.0" unit="V2/m2" />
    </ScalarVariable>
    <ScalarVariable name="Q2" valueReference="7" causality="parameter" description="LQR weight on v^2" variability="fixed">
      <Real start="100000.0" unit="V2.s2/m2" />
    </ScalarVariable>
    <ScalarVariable name="Q3" valueReference="8" causality="parameter" description="LQR weight on (i - i_r)^2" variability="fixed">
      <Real start="10000.0" unit="V2/A2" />
    </ScalarVariable>
    <ScalarVariable name="Qz" valueReference="9" causality="parameter" description="LQR weight on z^2 (z: integral of y - y_ref)" variability="fixed">
      <Real start="100000000.0" unit="V2/(m2.s2)" />
    </ScalarVariable>
    <ScalarVariable name="Ru" valueReference="10" causality="parameter" description="LQR input weight on (e - e_r)^2 (must be &gt; 0)" variability="fixed">
      <Real start="1.0" unit="1" />
    </ScalarVariable>
    <ScalarVariable name="p1" valueReference="11" causality="parameter" description="Desired closed-loop pole 1 (real; when use_lqr = false)" variability="fixed">
      <Real start="-5.0" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="p2" valueReference="12" causality="parameter" description="Desired closed-loop pole 2 (real; when use_lqr = false)" variability="fixed">
      <Real start="-10.0" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="p3" valueReference="13" causality="parameter" description="Desired closed-loop pole 3 (real; when use_lqr = false)" variability="fixed">
      <Real start="-20.0" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="p4" valueReference="14" causality="parameter" description="Desired closed-loop pole 4 (real; when use_lqr = false)" variability="fixed">
      <Real start="-3.0" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="consistent_operating_point" valueReference="15" causality="parameter" description="True: linearise at the equilibrium of the start value of y_ref; false: at y_op, i_op, e_op" variability="fixed">
      <Boolean start="true" />
    </ScalarVariable>
    <ScalarVariable name="y_op" valueReference="16" causality="parameter" description="Linearisation gap (consistent_operating_point = false)" variability="fixed">
      <Real start="0.06" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="i_op" valueReference="17" causality="parameter" description="Linearisation current (consistent_operating_point = false)" variability="fixed">
      <Real start="0.84" unit="A" />
    </ScalarVariable>
    <ScalarVariable name="e_op" valueReference="18" causality="parameter" description="Linearisation voltage (consistent_operating_point = false)" variability="fixed">
      <Real start="8.4" unit="V" />
    </ScalarVariable>
    <ScalarVariable name="M" valueReference="19" causality="parameter" description="Ball mass (model of the design and feedforward)" variability="fixed">
      <Real start="0.2" unit="kg" />
    </ScalarVariable>
    <ScalarVariable name="K" valueReference="20" causality="parameter" description="Magnet force constant (model)" variability="fixed">
      <Real start="0.01" unit="N.m2/A2" />
    </ScalarVariable>
    <ScalarVariable name="R" valueReference="21" causality="parameter" description="Coil resistance (model)" variability="fixed">
      <Real start="10.0" unit="Ohm" />
    </ScalarVariable>
    <ScalarVariable name="L" valueReference="22" causality="parameter" description="Coil inductance constant (model)" variability="fixed">
      <Real start="0.5" unit="H" />
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="23" causality="parameter" description="Gravitational acceleration (model)" variability="fixed">
      <Real start="9.8" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable name="limit_voltage" valueReference="24" causality="parameter" description="True: clip e to [e_min, e_max] with anti-windup" variability="fixed">
      <Boolean start="false" />
    </ScalarVariable>
    <ScalarVariable name="e_min" valueReference="25" causality="parameter" description="Lower voltage limit (when limit_voltage = true)" variability="fixed">
      <Real start="0.0" unit="V" />
    </ScalarVariable>
    <ScalarVariable name="e_max" valueReference="26" causality="parameter" description="Upper voltage limit (when limit_voltage = true)" variability="fixed">
      <Real start="24.0" unit="V" />
    </ScalarVariable>
    <ScalarVariable name="anti_windup" valueReference="27" causality="parameter" description="True: the integral stops while e is clipped and the gap error would push it further into the limit; false: it always integrates (windup)" variability="fixed">
      <Boolean start="true" />
    </ScalarVariable>
    <ScalarVariable name="K1" valueReference="28" causality="calculatedParameter" description="Servo gain on y - y_ref (u = K x convention)" initial="calculated" variability="fixed">
      <Real unit="V/m" />
    </ScalarVariable>
    <ScalarVariable name="K2" valueReference="29" causality="calculatedParameter" description="Servo gain on v (u = K x convention)" initial="calculated" variability="fixed">
      <Real unit="V.s/m" />
    </ScalarVariable>
    <ScalarVariable name="K3" valueReference="30" causality="calculatedParameter" description="Servo gain on i - i_r (u = K x convention)" initial="calculated" variability="fixed">
      <Real unit="V/A" />
    </ScalarVariable>
    <ScalarVariable name="Kz" valueReference="31" causality="calculatedParameter" description="Servo gain on the integral z of y - y_ref (u = K x convention)" initial="calculated" variability="fixed">
      <Real unit="V/(m.s)" />
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies="1 2 3 4" dependenciesKind="dependent dependent dependent dependent" />
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" />
      <Unknown index="29" />
      <Unknown index="30" />
      <Unknown index="31" />
      <Unknown index="32" />
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

<?xml version="1.0" encoding="UTF-8"?>
<!-- golden modelDescription, masked and canonical (tests/golden/__init__.py); after an intended change, regenerate it as docs/testing.md says -->
<fmiModelDescription author="mbss developers" description="MBSS full-order observer + state feedback (sec. III.b), measures y only" fmiVersion="3.0" generationDateAndTime="masked" generationTool="mbss native edition (C99, FMI glue of fmu_src/native)" instantiationToken="masked" license="MIT" modelName="MaglevObserverController" variableNamingConvention="structured" version="0.1.0">
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canHandleVariableCommunicationStepSize="true" canReturnEarlyAfterIntermediateUpdate="false" canSerializeFMUState="true" maxOutputDerivativeOrder="0" modelIdentifier="MaglevObserverController" needsExecutionTool="false" providesAdjointDerivatives="false" providesDirectionalDerivatives="false" providesEvaluateDiscreteStates="false" providesIntermediateUpdate="false" providesPerElementDependencies="false" />
  <UnitDefinitions>
    <Unit name="1/s">
      <BaseUnit s="-1" />
    </Unit>
    <Unit name="1/s2">
      <BaseUnit s="-2" />
    </Unit>
    <Unit name="A">
      <BaseUnit A="1" />
    </Unit>
    <Unit name="A/(m.s)">
      <BaseUnit A="1" m="-1" s="-1" />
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
    <Unit name="V/A">
      <BaseUnit A="-2" kg="1" m="2" s="-3" />
    </Unit>
    <Unit name="V/m">
      <BaseUnit A="-1" kg="1" m="1" s="-3" />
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
    <Float64 name="e" valueReference="1" causality="output" description="Coil voltage command (from the estimate)" unit="V" variability="continuous" />
    <Float64 name="y_hat" valueReference="2" causality="output" description="Estimated gap" unit="m" variability="continuous" />
    <Float64 name="v_hat" valueReference="3" causality="output" description="Estimated velocity" unit="m/s" variability="continuous" />
    <Float64 name="i_hat" valueReference="4" causality="output" description="Estimated coil current" unit="A" variability="continuous" />
    <Float64 name="p1" valueReference="5" causality="parameter" description="Desired closed-loop pole 1 (real)" start="-5.0" unit="1/s" variability="fixed" />
    <Float64 name="p2" valueReference="6" causality="parameter" description="Desired closed-loop pole 2 (real)" start="-10.0" unit="1/s" variability="fixed" />
    <Float64 name="p3" valueReference="7" causality="parameter" description="Desired closed-loop pole 3 (real)" start="-20.0" unit="1/s" variability="fixed" />
    <Float64 name="q1" valueReference="8" causality="parameter" description="Desired observer pole 1 (real)" start="-5.0" unit="1/s" variability="fixed" />
    <Float64 name="q2" valueReference="9" causality="parameter" description="Desired observer pole 2 (real)" start="-10.0" unit="1/s" variability="fixed" />
    <Float64 name="q3" valueReference="10" causality="parameter" description="Desired observer pole 3 (real)" start="-20.0" unit="1/s" variability="fixed" />
    <Boolean name="estimate_from_operating_point" valueReference="11" causality="parameter" description="True (the default): the gap and current estimates start at the operating point y_op, i_op; false: at y_hat_start, i_hat_start" start="true" variability="fixed" />
    <Float64 name="y_hat_start" valueReference="12" causality="parameter" description="Initial gap estimate (used when estimate_from_operating_point = false)" start="0.06" unit="m" variability="fixed" />
    <Float64 name="v_hat_start" valueReference="13" causality="parameter" description="Initial velocity estimate" start="0.0" unit="m/s" variability="fixed" />
    <Float64 name="i_hat_start" valueReference="14" causality="parameter" description="Initial current estimate (used when estimate_from_operating_point = false)" start="0.8" unit="A" variability="fixed" />
    <Float64 name="y_op" valueReference="15" causality="parameter" description="Operating-point gap (the set point of the controllers)" start="0.06" unit="m" variability="fixed" />
    <Float64 name="i_op" valueReference="16" causality="parameter" description="Operating-point coil current" start="0.8" unit="A" variability="fixed" />
    <Float64 name="e_op" valueReference="17" causality="parameter" description="Operating-point coil voltage" start="8.0" unit="V" variability="fixed" />
    <Boolean name="paper_matrices" valueReference="18" causality="parameter" description="True: A, B exactly as printed in eq. (20); false: the analytic Jacobian of eq. (9) at the operating point" start="true" variability="fixed" />
    <Float64 name="M" valueReference="19" causality="parameter" description="Ball mass (used when paper_matrices = false)" start="0.2" unit="kg" variability="fixed" />
    <Float64 name="K" valueReference="20" causality="parameter" description="Magnet force constant (used when paper_matrices = false)" start="0.01" unit="N.m2/A2" variability="fixed" />
    <Float64 name="R" valueReference="21" causality="parameter" description="Coil resistance (used when paper_matrices = false)" start="10.0" unit="Ohm" variability="fixed" />
    <Float64 name="L" valueReference="22" causality="parameter" description="Coil inductance constant (used when paper_matrices = false)" start="0.5" unit="H" variability="fixed" />
    <Float64 name="g" valueReference="23" causality="parameter" description="Gravitational acceleration (used when paper_matrices = false)" start="9.8" unit="m/s2" variability="fixed" />
    <Boolean name="limit_voltage" valueReference="24" causality="parameter" description="True: the voltage command is clipped to [e_min, e_max]; false (the default): no limit" start="false" variability="fixed" />
    <Float64 name="e_min" valueReference="25" causality="parameter" description="Lower voltage limit (used when limit_voltage = true)" start="0.0" unit="V" variability="fixed" />
    <Float64 name="e_max" valueReference="26" causality="parameter" description="Upper voltage limit (used when limit_voltage = true)" start="24.0" unit="V" variability="fixed" />
    <Float64 name="K1" valueReference="27" causality="calculatedParameter" description="State-feedback gain on y - y_op (pole placement; u = K x convention)" initial="calculated" unit="V/m" variability="fixed" />
    <Float64 name="K2" valueReference="28" causality="calculatedParameter" description="State-feedback gain on v (pole placement; u = K x convention)" initial="calculated" unit="V.s/m" variability="fixed" />
    <Float64 name="K3" valueReference="29" causality="calculatedParameter" description="State-feedback gain on i - i_op (pole placement; u = K x convention)" initial="calculated" unit="V/A" variability="fixed" />
    <Float64 name="G1" valueReference="30" causality="calculatedParameter" description="Observer gain on the output error, row 1 (eq. 32 convention: x_hat' = (A + G C) x_hat + B u - G y)" initial="calculated" unit="1/s" variability="fixed" />
    <Float64 name="G2" valueReference="31" causality="calculatedParameter" description="Observer gain on the output error, row 2 (eq. 32 convention: x_hat' = (A + G C) x_hat + B u - G y)" initial="calculated" unit="1/s2" variability="fixed" />
    <Float64 name="G3" valueReference="32" causality="calculatedParameter" description="Observer gain on the output error, row 3 (eq. 32 convention: x_hat' = (A + G C) x_hat + B u - G y)" initial="calculated" unit="A/(m.s)" variability="fixed" />
    <Float64 name="time" valueReference="33" causality="independent" description="Simulation time: the end of the last communication step" unit="s" variability="continuous" />
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies="" />
    <Output valueReference="2" dependencies="" />
    <Output valueReference="3" dependencies="" />
    <Output valueReference="4" dependencies="" />
    <InitialUnknown valueReference="1" />
    <InitialUnknown valueReference="2" />
    <InitialUnknown valueReference="3" />
    <InitialUnknown valueReference="4" />
    <InitialUnknown valueReference="27" />
    <InitialUnknown valueReference="28" />
    <InitialUnknown valueReference="29" />
    <InitialUnknown valueReference="30" />
    <InitialUnknown valueReference="31" />
    <InitialUnknown valueReference="32" />
  </ModelStructure>
</fmiModelDescription>

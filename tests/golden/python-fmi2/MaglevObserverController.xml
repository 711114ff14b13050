<?xml version="1.0" encoding="UTF-8"?>
<!-- golden modelDescription, masked and canonical (tests/golden/__init__.py); after an intended change, regenerate it as docs/testing.md says -->
<fmiModelDescription author="mbss developers" description="MBSS full-order observer + state feedback (sec. III.b), measures y only" fmiVersion="2.0" generationDateAndTime="masked" generationTool="PythonFMU 0.7.0" guid="masked" license="MIT" modelName="MaglevObserverController" variableNamingConvention="structured" version="0.1.0">
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" modelIdentifier="MaglevObserverController" needsExecutionTool="false" />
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
    <ScalarVariable name="e" valueReference="1" causality="output" description="Coil voltage command (from the estimate)" variability="continuous">
      <Real unit="V" />
    </ScalarVariable>
    <ScalarVariable name="y_hat" valueReference="2" causality="output" description="Estimated gap" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable name="v_hat" valueReference="3" causality="output" description="Estimated velocity" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="i_hat" valueReference="4" causality="output" description="Estimated coil current" variability="continuous">
      <Real unit="A" />
    </ScalarVariable>
    <ScalarVariable name="p1" valueReference="5" causality="parameter" description="Desired closed-loop pole 1 (real)" variability="fixed">
      <Real start="-5.0" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="p2" valueReference="6" causality="parameter" description="Desired closed-loop pole 2 (real)" variability="fixed">
      <Real start="-10.0" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="p3" valueReference="7" causality="parameter" description="Desired closed-loop pole 3 (real)" variability="fixed">
      <Real start="-20.0" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="q1" valueReference="8" causality="parameter" description="Desired observer pole 1 (real)" variability="fixed">
      <Real start="-5.0" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="q2" valueReference="9" causality="parameter" description="Desired observer pole 2 (real)" variability="fixed">
      <Real start="-10.0" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="q3" valueReference="10" causality="parameter" description="Desired observer pole 3 (real)" variability="fixed">
      <Real start="-20.0" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="estimate_from_operating_point" valueReference="11" causality="parameter" description="True (the default): the gap and current estimates start at the operating point y_op, i_op; false: at y_hat_start, i_hat_start" variability="fixed">
      <Boolean start="true" />
    </ScalarVariable>
    <ScalarVariable name="y_hat_start" valueReference="12" causality="parameter" description="Initial gap estimate (used when estimate_from_operating_point = false)" variability="fixed">
      <Real start="0.06" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="v_hat_start" valueReference="13" causality="parameter" description="Initial velocity estimate" variability="fixed">
      <Real start="0.0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="i_hat_start" valueReference="14" causality="parameter" description="Initial current estimate (used when estimate_from_operating_point = false)" variability="fixed">
      <Real start="0.8" unit="A" />
    </ScalarVariable>
    <ScalarVariable name="y_op" valueReference="15" causality="parameter" description="Operating-point gap (the set point of the controllers)" variability="fixed">
      <Real start="0.06" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="i_op" valueReference="16" causality="parameter" description="Operating-point coil current" variability="fixed">
      <Real start="0.8" unit="A" />
    </ScalarVariable>
    <ScalarVariable name="e_op" valueReference="17" causality="parameter" description="Operating-point coil voltage" variability="fixed">
      <Real start="8.0" unit="V" />
    </ScalarVariable>
    <ScalarVariable name="paper_matrices" valueReference="18" causality="parameter" description="True: A, B exactly as printed in eq. (20); false: the analytic Jacobian of eq. (9) at the operating point" variability="fixed">
      <Boolean start="true" />
    </ScalarVariable>
    <ScalarVariable name="M" valueReference="19" causality="parameter" description="Ball mass (used when paper_matrices = false)" variability="fixed">
      <Real start="0.2" unit="kg" />
    </ScalarVariable>
    <ScalarVariable name="K" valueReference="20" causality="parameter" description="Magnet force constant (used when paper_matrices = false)" variability="fixed">
      <Real start="0.01" unit="N.m2/A2" />
    </ScalarVariable>
    <ScalarVariable name="R" valueReference="21" causality="parameter" description="Coil resistance (used when paper_matrices = false)" variability="fixed">
      <Real start="10.0" unit="Ohm" />
    </ScalarVariable>
    <ScalarVariable name="L" valueReference="22" causality="parameter" description="Coil inductance constant (used when paper_matrices = false)" variability="fixed">
      <Real start="0.5" unit="H" />
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="23" causality="parameter" description="Gravitational acceleration (used when paper_matrices = false)" variability="fixed">
      <Real start="9.8" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable name="limit_voltage" valueReference="24" causality="parameter" description="True: the voltage command is clipped to [e_min, e_max]; false (the default): no limit" variability="fixed">
      <Boolean start="false" />
    </ScalarVariable>
    <ScalarVariable name="e_min" valueReference="25" causality="parameter" description="Lower voltage limit (used when limit_voltage = true)" variability="fixed">
      <Real start="0.0" unit="V" />
    </ScalarVariable>
    <ScalarVariable name="e_max" valueReference="26" causality="parameter" description="Upper voltage limit (used when limit_voltage = true)" variability="fixed">
      <Real start="24.0" unit="V" />
    </ScalarVariable>
    <ScalarVariable name="K1" valueReference="27" causality="calculatedParameter" description="State-feedback gain on y - y_op (pole placement; u = K x convention)" initial="calculated" variability="fixed">
      <Real unit="V/m" />
    </ScalarVariable>
    <ScalarVariable name="K2" valueReference="28" causality="calculatedParameter" description="State-feedback gain on v (pole placement; u = K x convention)" initial="calculated" variability="fixed">
      <Real unit="V.s/m" />
    </ScalarVariable>
    <ScalarVariable name="K3" valueReference="29" causality="calculatedParameter" description="State-feedback gain on i - i_op (pole placement; u = K x convention)" initial="calculated" variability="fixed">
      <Real unit="V/A" />
    </ScalarVariable>
    <ScalarVariable name="G1" valueReference="30" causality="calculatedParameter" description="Observer gain on the output error, row 1 (eq. 32 convention: x_hat' = (A + G C) x_hat + B u - G y)" initial="calculated" variability="fixed">
      <Real unit="1/s" />
    </ScalarVariable>
    <ScalarVariable name="G2" valueReference="31" causality="calculatedParameter" description="Observer gain on the output error, row 2 (eq. 32 convention: x_hat' = (A + G C) x_hat + B u - G y)" initial="calculated" variability="fixed">
      <Real unit="1/s2" />
    </ScalarVariable>
    <ScalarVariable name="G3" valueReference="32" causality="calculatedParameter" description="Observer gain on the output error, row 3 (eq. 32 convention: x_hat' = (A + G C) x_hat + B u - G y)" initial="calculated" variability="fixed">
      <Real unit="A/(m.s)" />
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="" />
      <Unknown index="3" dependencies="" />
      <Unknown index="4" dependencies="" />
      <Unknown index="5" dependencies="" />
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" />
      <Unknown index="3" />
      <Unknown index="4" />
      <Unknown index="5" />
      <Unknown index="28" />
      <Unknown index="29" />
      <Unknown index="30" />
      <Unknown index="31" />
      <Unknown index="32" />
      <Unknown index="33" />
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

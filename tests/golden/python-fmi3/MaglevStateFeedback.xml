<?xml version="1.0" encoding="UTF-8"?>
<!-- golden modelDescription, masked and canonical (tests/golden/__init__.py); after an intended change, regenerate it as docs/testing.md says -->
<fmiModelDescription author="mbss developers" description="MBSS pole-placement state feedback (sec. III.a), e = e_op + K (x - x_op)" fmiVersion="3.0" generationDateAndTime="masked" generationTool="PythonFMU3 0.3.4" instantiationToken="masked" license="MIT" modelName="MaglevStateFeedback" variableNamingConvention="structured" version="0.1.0">
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canHandleVariableCommunicationStepSize="true" canSerializeFMUState="true" modelIdentifier="MaglevStateFeedback" needsExecutionTool="false" />
  <UnitDefinitions>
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
    <Float64 name="v" valueReference="1" causality="input" description="Measured ball velocity" start="0.0" unit="m/s" variability="continuous" />
    <Float64 name="i" valueReference="2" causality="input" description="Measured coil current" start="0.8" unit="A" variability="continuous" />
    <Float64 name="e" valueReference="3" causality="output" description="Coil voltage command" unit="V" variability="continuous" />
    <Float64 name="p1" valueReference="4" causality="parameter" description="Desired closed-loop pole 1 (real)" start="-5.0" unit="1/s" variability="fixed" />
    <Float64 name="p2" valueReference="5" causality="parameter" description="Desired closed-loop pole 2 (real)" start="-10.0" unit="1/s" variability="fixed" />
    <Float64 name="p3" valueReference="6" causality="parameter" description="Desired closed-loop pole 3 (real)" start="-20.0" unit="1/s" variability="fixed" />
    <Float64 name="y_op" valueReference="7" causality="parameter" description="Operating-point gap (the set point of the controllers)" start="0.06" unit="m" variability="fixed" />
    <Float64 name="i_op" valueReference="8" causality="parameter" description="Operating-point coil current" start="0.8" unit="A" variability="fixed" />
    <Float64 name="e_op" valueReference="9" causality="parameter" description="Operating-point coil voltage" start="8.0" unit="V" variability="fixed" />
    <Boolean name="paper_matrices" valueReference="10" causality="parameter" description="True: A, B exactly as printed in eq. (20); false: the analytic Jacobian of eq. (9) at the operating point" start="true" variability="fixed" />
    <Float64 name="M" valueReference="11" causality="parameter" description="Ball mass (used when paper_matrices = false)" start="0.2" unit="kg" variability="fixed" />
    <Float64 name="K" valueReference="12" causality="parameter" description="Magnet force constant (used when paper_matrices = false)" start="0.01" unit="N.m2/A2" variability="fixed" />
    <Float64 name="R" valueReference="13" causality="parameter" description="Coil resistance (used when paper_matrices = false)" start="10.0" unit="Ohm" variability="fixed" />
    <Float64 name="L" valueReference="14" causality="parameter" description="Coil inductance constant (used when paper_matrices = false)" start="0.5" unit="H" variability="fixed" />
    <Float64 name="g" valueReference="15" causality="parameter" description="Gravitational acceleration (used when paper_matrices = false)" start="9.8" unit="m/s2" variability="fixed" />
    <Boolean name="limit_voltage" valueReference="16" causality="parameter" description="True: the voltage command is clipped to [e_min, e_max]; false (the default): no limit" start="false" variability="fixed" />
    <Float64 name="e_min" valueReference="17" causality="parameter" description="Lower voltage limit (used when limit_voltage = true)" start="0.0" unit="V" variability="fixed" />
    <Float64 name="e_max" valueReference="18" causality="parameter" description="Upper voltage limit (used when limit_voltage = true)" start="24.0" unit="V" variability="fixed" />
    <Float64 name="K1" valueReference="19" causality="calculatedParameter" description="State-feedback gain on y - y_op (pole placement; u = K x convention)" initial="calculated" unit="V/m" variability="fixed" />
    <Float64 name="K2" valueReference="20" causality="calculatedParameter" description="State-feedback gain on v (pole placement; u = K x convention)" initial="calculated" unit="V.s/m" variability="fixed" />
    <Float64 name="K3" valueReference="21" causality="calculatedParameter" description="State-feedback gain on i - i_op (pole placement; u = K x convention)" initial="calculated" unit="V/A" variability="fixed" />
    <Float64 name="time" valueReference="22" causality="independent" description="Simulation time: the end of the last communication step" unit="s" variability="continuous" />
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies="0 1 2" dependenciesKind="dependent dependent dependent" />
    <InitialUnknown valueReference="3" />
    <InitialUnknown valueReference="19" />
    <InitialUnknown valueReference="20" />
    <InitialUnknown valueReference="21" />
  </ModelStructure>
</fmiModelDescription>

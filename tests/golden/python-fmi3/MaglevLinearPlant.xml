<?xml version="1.0" encoding="UTF-8"?>
<!-- golden modelDescription, masked and canonical (tests/golden/__init__.py); after an intended change, regenerate it as docs/testing.md says -->
<fmiModelDescription author="mbss developers" description="Magnetic ball suspension system, linearised model of eq. (20)" fmiVersion="3.0" generationDateAndTime="masked" generationTool="PythonFMU3 0.3.4" instantiationToken="masked" license="MIT" modelName="MaglevLinearPlant" variableNamingConvention="structured" version="0.1.0">
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canHandleVariableCommunicationStepSize="true" canSerializeFMUState="true" modelIdentifier="MaglevLinearPlant" needsExecutionTool="false" />
  <UnitDefinitions>
    <Unit name="A">
      <BaseUnit A="1" />
    </Unit>
    <Unit name="H">
      <BaseUnit A="-2" kg="1" m="2" s="-2" />
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2" />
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
    <Float64 name="e" valueReference="0" causality="input" description="Coil voltage, held over the communication step" start="8.0" unit="V" variability="continuous" />
    <Float64 name="y" valueReference="1" causality="output" description="Gap between magnet face reference and ball (positive downward)" unit="m" variability="continuous" />
    <Float64 name="v" valueReference="2" causality="output" description="Ball velocity (positive downward)" unit="m/s" variability="continuous" />
    <Float64 name="i" valueReference="3" causality="output" description="Coil current" unit="A" variability="continuous" />
    <Boolean name="contact" valueReference="4" causality="output" description="True while the ball is held at the magnet face y = y_min" variability="discrete" />
    <Float64 name="M" valueReference="5" causality="parameter" description="Ball mass" start="0.2" unit="kg" variability="fixed" />
    <Float64 name="K" valueReference="6" causality="parameter" description="Magnet force constant: F = K i^2 / y^2" start="0.01" unit="N.m2/A2" variability="fixed" />
    <Float64 name="R" valueReference="7" causality="parameter" description="Coil resistance" start="10.0" unit="Ohm" variability="fixed" />
    <Float64 name="L" valueReference="8" causality="parameter" description="Coil inductance constant: inductance L / y (eq. 5)" start="0.5" unit="H" variability="fixed" />
    <Float64 name="g" valueReference="9" causality="parameter" description="Gravitational acceleration" start="9.8" unit="m/s2" variability="fixed" />
    <Float64 name="y_start" valueReference="10" causality="parameter" description="Initial gap" start="0.06" unit="m" variability="fixed" />
    <Float64 name="v_start" valueReference="11" causality="parameter" description="Initial velocity" start="0.0" unit="m/s" variability="fixed" />
    <Float64 name="i_start" valueReference="12" causality="parameter" description="Initial coil current" start="0.8" unit="A" variability="fixed" />
    <Float64 name="y_min" valueReference="13" causality="parameter" description="Magnet-face position: the smallest gap the ball can reach" start="0.005" unit="m" variability="fixed" />
    <Float64 name="y_op" valueReference="14" causality="parameter" description="Operating-point gap (the set point of the controllers)" start="0.06" unit="m" variability="fixed" />
    <Float64 name="i_op" valueReference="15" causality="parameter" description="Operating-point coil current" start="0.8" unit="A" variability="fixed" />
    <Float64 name="e_op" valueReference="16" causality="parameter" description="Operating-point coil voltage" start="8.0" unit="V" variability="fixed" />
    <Boolean name="paper_matrices" valueReference="17" causality="parameter" description="True: A, B exactly as printed in eq. (20); false: the analytic Jacobian of eq. (9) at the operating point" start="true" variability="fixed" />
    <Float64 name="f_d" valueReference="18" causality="input" description="External force on the ball, positive downward (a disturbance), held over the communication step" start="0.0" unit="N" variability="continuous" />
    <Float64 name="time" valueReference="19" causality="independent" description="Simulation time: the end of the last communication step" unit="s" variability="continuous" />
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
  </ModelStructure>
</fmiModelDescription>

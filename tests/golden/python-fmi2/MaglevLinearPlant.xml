<?xml version="1.0" encoding="UTF-8"?>
<!-- golden modelDescription, masked and canonical (tests/golden/__init__.py); after an intended change, regenerate it as docs/testing.md says -->
<fmiModelDescription author="mbss developers" description="Magnetic ball suspension system, linearised model of eq. (20)" fmiVersion="2.0" generationDateAndTime="masked" generationTool="PythonFMU 0.7.0" guid="masked" license="MIT" modelName="MaglevLinearPlant" variableNamingConvention="structured" version="0.1.0">
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" modelIdentifier="MaglevLinearPlant" needsExecutionTool="false" />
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
    <ScalarVariable name="e" valueReference="0" causality="input" description="Coil voltage, held over the communication step" variability="continuous">
      <Real start="8.0" unit="V" />
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" description="Gap between magnet face reference and ball (positive downward)" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="2" causality="output" description="Ball velocity (positive downward)" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="i" valueReference="3" causality="output" description="Coil current" variability="continuous">
      <Real unit="A" />
    </ScalarVariable>
    <ScalarVariable name="contact" valueReference="4" causality="output" description="True while the ball is held at the magnet face y = y_min" variability="discrete">
      <Boolean />
    </ScalarVariable>
    <ScalarVariable name="M" valueReference="5" causality="parameter" description="Ball mass" variability="fixed">
      <Real start="0.2" unit="kg" />
    </ScalarVariable>
    <ScalarVariable name="K" valueReference="6" causality="parameter" description="Magnet force constant: F = K i^2 / y^2" variability="fixed">
      <Real start="0.01" unit="N.m2/A2" />
    </ScalarVariable>
    <ScalarVariable name="R" valueReference="7" causality="parameter" description="Coil resistance" variability="fixed">
      <Real start="10.0" unit="Ohm" />
    </ScalarVariable>
    <ScalarVariable name="L" valueReference="8" causality="parameter" description="Coil inductance constant: inductance L / y (eq. 5)" variability="fixed">
      <Real start="0.5" unit="H" />
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="9" causality="parameter" description="Gravitational acceleration" variability="fixed">
      <Real start="9.8" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable name="y_start" valueReference="10" causality="parameter" description="Initial gap" variability="fixed">
      <Real start="0.06" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="v_start" valueReference="11" causality="parameter" description="Initial velocity" variability="fixed">
      <Real start="0.0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable name="i_start" valueReference="12" causality="parameter" description="Initial coil current" variability="fixed">
      <Real start="0.8" unit="A" />
    </ScalarVariable>
    <ScalarVariable name="y_min" valueReference="13" causality="parameter" description="Magnet-face position: the smallest gap the ball can reach" variability="fixed">
      <Real start="0.005" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="y_op" valueReference="14" causality="parameter" description="Operating-point gap (the set point of the controllers)" variability="fixed">
      <Real start="0.06" unit="m" />
    </ScalarVariable>
    <ScalarVariable name="i_op" valueReference="15" causality="parameter" description="Operating-point coil current" variability="fixed">
      <Real start="0.8" unit="A" />
    </ScalarVariable>
    <ScalarVariable name="e_op" valueReference="16" causality="parameter" description="Operating-point coil voltage" variability="fixed">
      <Real start="8.0" unit="V" />
    </ScalarVariable>
    <ScalarVariable name="paper_matrices" valueReference="17" causality="parameter" description="True: A, B exactly as printed in eq. (20); false: the analytic Jacobian of eq. (9) at the operating point" variability="fixed">
      <Boolean start="true" />
    </ScalarVariable>
    <ScalarVariable name="f_d" valueReference="18" causality="input" description="External force on the ball, positive downward (a disturbance), held over the communication step" variability="continuous">
      <Real start="0.0" unit="N" />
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
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

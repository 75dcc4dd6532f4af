<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="SixMotorController_thesis_law" guid="{5c895dcc-0a23-8485-49b1-4665894416c4}" description="Flight controller for the SixMotor plant: the thesis&apos;s PD law (law = &quot;thesis&quot;) or the cascaded position controller (law = &quot;cascaded&quot;), allocation through the airframe&apos;s E_B pseudo-inverse; outputs motor voltages and rotor speed references" author="multirotor-fmu developers" version="0.1.0" license="MIT OR Apache-2.0" generationTool="fmi-export 0.1.0" generationDateAndTime="2026-01-01T00:00:00Z" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="SixMotorController_thesis_law" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Messages with status fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages with status fmi2Discard"/>
    <Category name="logStatusError" description="Messages with status fmi2Error (always reported)"/>
    <Category name="logStatusFatal" description="Messages with status fmi2Fatal (always reported)"/>
    <Category name="logCalls" description="Every FMI function call with its arguments"/>
    <Category name="logAll" description="Enables all categories"/>
    <Category name="logModel" description="Model events"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>
  <ModelVariables>
    <!-- Index 1 -->
    <ScalarVariable name="preset" valueReference="38" description="The controller&apos;s model of the vehicle (mass, inertia, rotors, motors): a preset name from resources/presets/ or a path" causality="parameter" variability="fixed">
      <String start="six-motor"/>
    </ScalarVariable>
    <!-- Index 2 -->
    <ScalarVariable name="law" valueReference="39" description="&quot;cascaded&quot;: position -&gt; velocity -&gt; attitude -&gt; rate with saturation-aware allocation; &quot;thesis&quot;: the thesis&apos;s PD law (quadrotor: roll, pitch, yaw, altitude; six-motor: x, z, roll, yaw with the pushers)" causality="parameter" variability="fixed">
      <String start="thesis"/>
    </ScalarVariable>
    <!-- Index 3 -->
    <ScalarVariable name="max_horizontal_speed" valueReference="0" description="Cascaded law: speed limit of the horizontal velocity command" causality="parameter" variability="fixed">
      <Real unit="m/s" min="0" start="10"/>
    </ScalarVariable>
    <!-- Index 4 -->
    <ScalarVariable name="max_climb_speed" valueReference="1" description="Cascaded law: climb speed limit" causality="parameter" variability="fixed">
      <Real unit="m/s" min="0" start="2"/>
    </ScalarVariable>
    <!-- Index 5 -->
    <ScalarVariable name="max_descent_speed" valueReference="2" description="Cascaded law: descent speed limit" causality="parameter" variability="fixed">
      <Real unit="m/s" min="0" start="1.5"/>
    </ScalarVariable>
    <!-- Index 6 -->
    <ScalarVariable name="max_tilt" valueReference="3" description="Cascaded law: largest tilt of the lifting thrust from the vertical" causality="parameter" variability="fixed">
      <Real unit="rad" min="0" start="0.6108652381980153"/>
    </ScalarVariable>
    <!-- Index 7 -->
    <ScalarVariable name="braking_acceleration" valueReference="4" description="Cascaded law: deceleration planned when approaching a target" causality="parameter" variability="fixed">
      <Real unit="m/s2" min="0" start="3"/>
    </ScalarVariable>
    <!-- Index 8 -->
    <ScalarVariable name="x" valueReference="5" description="Position x, world frame" causality="input" variability="continuous">
      <Real unit="m" min="-100000000" max="100000000" start="0"/>
    </ScalarVariable>
    <!-- Index 9 -->
    <ScalarVariable name="y" valueReference="6" description="Position y, world frame" causality="input" variability="continuous">
      <Real unit="m" min="-100000000" max="100000000" start="0"/>
    </ScalarVariable>
    <!-- Index 10 -->
    <ScalarVariable name="z" valueReference="7" description="Height above the floor, world frame (z up); never negative" causality="input" variability="continuous">
      <Real unit="m" min="-100000000" max="100000000" start="0"/>
    </ScalarVariable>
    <!-- Index 11 -->
    <ScalarVariable name="qw" valueReference="8" description="Attitude quaternion, scalar part (body to world)" causality="input" variability="continuous">
      <Real unit="1" min="-10" max="10" start="1"/>
    </ScalarVariable>
    <!-- Index 12 -->
    <ScalarVariable name="qx" valueReference="9" description="Attitude quaternion, x" causality="input" variability="continuous">
      <Real unit="1" min="-10" max="10" start="0"/>
    </ScalarVariable>
    <!-- Index 13 -->
    <ScalarVariable name="qy" valueReference="10" description="Attitude quaternion, y" causality="input" variability="continuous">
      <Real unit="1" min="-10" max="10" start="0"/>
    </ScalarVariable>
    <!-- Index 14 -->
    <ScalarVariable name="qz" valueReference="11" description="Attitude quaternion, z" causality="input" variability="continuous">
      <Real unit="1" min="-10" max="10" start="0"/>
    </ScalarVariable>
    <!-- Index 15 -->
    <ScalarVariable name="vx" valueReference="12" description="Velocity x, world frame" causality="input" variability="continuous">
      <Real unit="m/s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- Index 16 -->
    <ScalarVariable name="vy" valueReference="13" description="Velocity y, world frame" causality="input" variability="continuous">
      <Real unit="m/s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- Index 17 -->
    <ScalarVariable name="vz" valueReference="14" description="Velocity z, world frame" causality="input" variability="continuous">
      <Real unit="m/s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- Index 18 -->
    <ScalarVariable name="p" valueReference="15" description="Angular rate about body x" causality="input" variability="continuous">
      <Real unit="rad/s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- Index 19 -->
    <ScalarVariable name="q" valueReference="16" description="Angular rate about body y" causality="input" variability="continuous">
      <Real unit="rad/s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- Index 20 -->
    <ScalarVariable name="r" valueReference="17" description="Angular rate about body z" causality="input" variability="continuous">
      <Real unit="rad/s" min="-10000" max="10000" start="0"/>
    </ScalarVariable>
    <!-- Index 21 -->
    <ScalarVariable name="x_ref" valueReference="18" description="Position reference x, world (thesis six-motor law and cascaded)" causality="input" variability="continuous">
      <Real unit="m" min="-100000000" max="100000000" start="0"/>
    </ScalarVariable>
    <!-- Index 22 -->
    <ScalarVariable name="y_ref" valueReference="19" description="Position reference y, world (cascaded)" causality="input" variability="continuous">
      <Real unit="m" min="-100000000" max="100000000" start="0"/>
    </ScalarVariable>
    <!-- Index 23 -->
    <ScalarVariable name="z_ref" valueReference="20" description="Height reference (all laws)" causality="input" variability="continuous">
      <Real unit="m" min="-100000000" max="100000000" start="0"/>
    </ScalarVariable>
    <!-- Index 24 -->
    <ScalarVariable name="phi_ref" valueReference="21" description="Roll reference (thesis laws)" causality="input" variability="continuous">
      <Real unit="rad" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- Index 25 -->
    <ScalarVariable name="theta_ref" valueReference="22" description="Pitch reference (thesis quadrotor law)" causality="input" variability="continuous">
      <Real unit="rad" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- Index 26 -->
    <ScalarVariable name="psi_ref" valueReference="23" description="Yaw reference (all laws)" causality="input" variability="continuous">
      <Real unit="rad" min="-1000000" max="1000000" start="0"/>
    </ScalarVariable>
    <!-- Index 27 -->
    <ScalarVariable name="supply_voltage" valueReference="24" description="Battery voltage: its low-pass filtered value limits the rotor speeds the allocation may ask for" causality="input" variability="continuous">
      <Real unit="V" min="0" start="4.2"/>
    </ScalarVariable>
    <!-- Index 28 -->
    <ScalarVariable name="supply_filter_time_constant" valueReference="25" description="Time constant of the first-order filter on the measured battery voltage" causality="parameter" variability="fixed">
      <Real unit="s" min="1e-6" start="0.05"/>
    </ScalarVariable>
    <!-- Index 29 -->
    <ScalarVariable name="voltage_1" valueReference="26" description="Terminal voltage command for motor 1" causality="output" variability="continuous">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- Index 30 -->
    <ScalarVariable name="voltage_2" valueReference="27" description="Terminal voltage command for motor 2" causality="output" variability="continuous">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- Index 31 -->
    <ScalarVariable name="voltage_3" valueReference="28" description="Terminal voltage command for motor 3" causality="output" variability="continuous">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- Index 32 -->
    <ScalarVariable name="voltage_4" valueReference="29" description="Terminal voltage command for motor 4" causality="output" variability="continuous">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- Index 33 -->
    <ScalarVariable name="voltage_5" valueReference="30" description="Terminal voltage command for motor 5" causality="output" variability="continuous">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- Index 34 -->
    <ScalarVariable name="voltage_6" valueReference="31" description="Terminal voltage command for motor 6" causality="output" variability="continuous">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- Index 35 -->
    <ScalarVariable name="rotor_speed_ref_1" valueReference="32" description="Rotor speed reference for rotor 1" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- Index 36 -->
    <ScalarVariable name="rotor_speed_ref_2" valueReference="33" description="Rotor speed reference for rotor 2" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- Index 37 -->
    <ScalarVariable name="rotor_speed_ref_3" valueReference="34" description="Rotor speed reference for rotor 3" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- Index 38 -->
    <ScalarVariable name="rotor_speed_ref_4" valueReference="35" description="Rotor speed reference for rotor 4" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- Index 39 -->
    <ScalarVariable name="rotor_speed_ref_5" valueReference="36" description="Rotor speed reference for rotor 5" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- Index 40 -->
    <ScalarVariable name="rotor_speed_ref_6" valueReference="37" description="Rotor speed reference for rotor 6" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="29" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="30" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="31" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="32" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="33" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="34" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="35" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="36" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="37" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="38" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="39" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="40" dependencies="8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Motor_six_motor" guid="{89666b63-f797-10ef-8dfe-de0609794d52}" description="DC motor with gearbox and propeller (thesis 2-47..2-66): voltage in; rotor speed, current, shaft torque, thrust and electrical power out; optional inductance; terminal voltage clamped to the supply" author="multirotor-fmu developers" version="0.1.0" license="MIT OR Apache-2.0" generationTool="fmi-export 0.1.0" generationDateAndTime="2026-01-01T00:00:00Z" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Motor_six_motor" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="Ohm">
      <BaseUnit kg="1" m="2" s="-3" A="-2"/>
    </Unit>
    <Unit name="H">
      <BaseUnit kg="1" m="2" s="-2" A="-2"/>
    </Unit>
    <Unit name="V.s/rad">
      <BaseUnit kg="1" m="2" s="-2" A="-1" rad="-1"/>
    </Unit>
    <Unit name="N.m/A">
      <BaseUnit kg="1" m="2" s="-2" A="-1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="A">
      <BaseUnit A="1"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
    </Unit>
    <Unit name="N.s2/rad2">
      <BaseUnit kg="1" m="1" rad="-2"/>
    </Unit>
    <Unit name="N.m.s2/rad2">
      <BaseUnit kg="1" m="2" rad="-2"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="W">
      <BaseUnit kg="1" m="2" s="-3"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Messages with status fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages with status fmi2Discard"/>
    <Category name="logStatusError" description="Messages with status fmi2Error (always reported)"/>
    <Category name="logStatusFatal" description="Messages with status fmi2Fatal (always reported)"/>
    <Category name="logCalls" description="Every FMI function call with its arguments"/>
    <Category name="logAll" description="Enables all categories"/>
    <Category name="logModel" description="Model events: clamped voltage"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <!-- Index 1 -->
    <ScalarVariable name="preset" valueReference="31" description="Preset whose motor and propeller give the defaults (a name from resources/presets/ or a path)" causality="parameter" variability="fixed">
      <String start="six-motor"/>
    </ScalarVariable>
    <!-- Index 2 -->
    <ScalarVariable name="driver" valueReference="32" description="Motor driver: &quot;diode&quot; (low-side switch and freewheeling diode: the current never reverses, a faster propeller coasts down) or &quot;synchronous&quot; (half bridge, complementary PWM: the current may reverse, braking the propeller and charging the battery); the preset&apos;s value unless set" causality="parameter" variability="fixed">
      <String start="synchronous"/>
    </ScalarVariable>
    <!-- Index 3 -->
    <ScalarVariable name="resistance" valueReference="0" description="R: armature resistance" causality="parameter" variability="fixed">
      <Real unit="Ohm" min="0" start="0.22"/>
    </ScalarVariable>
    <!-- Index 4 -->
    <ScalarVariable name="inductance" valueReference="1" description="L: armature inductance (0: current algebraic, the thesis&apos;s model)" causality="parameter" variability="fixed">
      <Real unit="H" min="0" start="0"/>
    </ScalarVariable>
    <!-- Index 5 -->
    <ScalarVariable name="back_emf_constant" valueReference="2" description="K_E: back-EMF constant" causality="parameter" variability="fixed">
      <Real unit="V.s/rad" min="0" start="0.000367"/>
    </ScalarVariable>
    <!-- Index 6 -->
    <ScalarVariable name="torque_constant" valueReference="3" description="K_M: torque constant" causality="parameter" variability="fixed">
      <Real unit="N.m/A" min="0" start="0.000367"/>
    </ScalarVariable>
    <!-- Index 7 -->
    <ScalarVariable name="motor_inertia" valueReference="4" description="J_M: motor rotor inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" min="0" start="5e-9"/>
    </ScalarVariable>
    <!-- Index 8 -->
    <ScalarVariable name="gear_ratio" valueReference="5" description="N = motor speed / propeller speed" causality="parameter" variability="fixed">
      <Real unit="1" min="0" start="6.2"/>
    </ScalarVariable>
    <!-- Index 9 -->
    <ScalarVariable name="gearbox_efficiency" valueReference="6" description="eta: gearbox efficiency (0, 1]" causality="parameter" variability="fixed">
      <Real unit="1" min="0" start="0.9"/>
    </ScalarVariable>
    <!-- Index 10 -->
    <ScalarVariable name="max_voltage" valueReference="7" description="Largest terminal voltage the driver applies" causality="parameter" variability="fixed">
      <Real unit="V" min="0" start="4.2"/>
    </ScalarVariable>
    <!-- Index 11 -->
    <ScalarVariable name="driver_efficiency" valueReference="8" description="eta_d: efficiency of the driver&apos;s power stage (0, 1]: the supply delivers v i / eta_d driving, eta_d v i braking" causality="parameter" variability="fixed">
      <Real unit="1" min="0" start="1"/>
    </ScalarVariable>
    <!-- Index 12 -->
    <ScalarVariable name="driver_quiescent_current" valueReference="9" description="I_q: current the driver draws from the supply whatever the motor does" causality="parameter" variability="fixed">
      <Real unit="A" min="0" start="0"/>
    </ScalarVariable>
    <!-- Index 13 -->
    <ScalarVariable name="no_load_current" valueReference="10" description="I_0: no-load current, the Coulomb friction torque K_M I_0 on the motor shaft (below the stall current max_voltage / resistance)" causality="parameter" variability="fixed">
      <Real unit="A" min="0" start="0.25"/>
    </ScalarVariable>
    <!-- Index 14 -->
    <ScalarVariable name="viscous_friction" valueReference="11" description="c_v: viscous friction torque c_v w_M on the motor shaft" causality="parameter" variability="fixed">
      <Real unit="N.m.s/rad" min="0" start="0"/>
    </ScalarVariable>
    <!-- Index 15 -->
    <ScalarVariable name="rotor" valueReference="29" description="Which rotor of the preset this motor drives (1 = the first [[rotor]]): the propeller parameters default to that rotor&apos;s, with its own overrides" causality="parameter" variability="fixed">
      <Integer min="1" start="1"/>
    </ScalarVariable>
    <!-- Index 16 -->
    <ScalarVariable name="thrust_coefficient" valueReference="12" description="b: thrust = b W^2 (static)" causality="parameter" variability="fixed">
      <Real unit="N.s2/rad2" min="0" start="2.4e-7"/>
    </ScalarVariable>
    <!-- Index 17 -->
    <ScalarVariable name="drag_torque_coefficient" valueReference="13" description="d: propeller torque = d W^2" causality="parameter" variability="fixed">
      <Real unit="N.m.s2/rad2" min="0" start="1.72e-9"/>
    </ScalarVariable>
    <!-- Index 18 -->
    <ScalarVariable name="propeller_inertia" valueReference="14" description="J_P: propeller inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" min="0" start="6e-7"/>
    </ScalarVariable>
    <!-- Index 19 -->
    <ScalarVariable name="propeller_diameter" valueReference="15" description="Propeller diameter (advance ratio)" causality="parameter" variability="fixed">
      <Real unit="m" min="0" start="0.085"/>
    </ScalarVariable>
    <!-- Index 20 -->
    <ScalarVariable name="advance_ratio_enabled" valueReference="30" description="Thrust falls with the advance ratio J: CT(J)/CT(0) = 1 + c1 J + c2 J^2 on the preset&apos;s fit range (straight to the static value below it, the fit&apos;s tangent beyond it), the static value for J &lt;= 0" causality="parameter" variability="fixed">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- Index 21 -->
    <ScalarVariable name="advance_ratio_ct_linear" valueReference="16" description="c1 of CT(J)/CT(0)" causality="parameter" variability="fixed">
      <Real unit="1" start="-0.00506"/>
    </ScalarVariable>
    <!-- Index 22 -->
    <ScalarVariable name="advance_ratio_ct_quadratic" valueReference="17" description="c2 of CT(J)/CT(0)" causality="parameter" variability="fixed">
      <Real unit="1" start="-0.947"/>
    </ScalarVariable>
    <!-- Index 23 -->
    <ScalarVariable name="rotor_speed_start" valueReference="18" description="Initial propeller speed" causality="parameter" variability="fixed">
      <Real unit="rad/s" min="0" start="0"/>
    </ScalarVariable>
    <!-- Index 24 -->
    <ScalarVariable name="voltage" valueReference="19" description="Commanded terminal voltage (clamped to [0, min(supply_voltage, max_voltage)])" causality="input" variability="continuous">
      <Real unit="V" min="0" max="4.2" start="0"/>
    </ScalarVariable>
    <!-- Index 25 -->
    <ScalarVariable name="supply_voltage" valueReference="20" description="Battery terminal voltage available to the driver" causality="input" variability="continuous">
      <Real unit="V" min="0" start="4.2"/>
    </ScalarVariable>
    <!-- Index 26 -->
    <ScalarVariable name="axial_airspeed" valueReference="21" description="Airspeed along the thrust axis into the propeller (advance ratio)" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- Index 27 -->
    <ScalarVariable name="rotor_speed" valueReference="22" description="Propeller speed" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- Index 28 -->
    <ScalarVariable name="current" valueReference="23" description="Armature current (negative while a synchronous driver brakes)" causality="output" variability="continuous">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- Index 29 -->
    <ScalarVariable name="shaft_torque" valueReference="24" description="Torque the gearbox delivers to the propeller shaft: eta N (K_M i - T_f) driving, N (K_M i - T_f) / eta braking, T_f the no-load friction on the motor shaft" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- Index 30 -->
    <ScalarVariable name="thrust" valueReference="25" description="Propeller thrust b W^2 (times CT(J)/CT(0) when the advance-ratio effect is on)" causality="output" variability="continuous">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- Index 31 -->
    <ScalarVariable name="electrical_power" valueReference="26" description="Terminal voltage times current" causality="output" variability="continuous">
      <Real unit="W"/>
    </ScalarVariable>
    <!-- Index 32 -->
    <ScalarVariable name="supply_current" valueReference="27" description="Current the driver draws from supply_voltage: (v i / eta_d + supply_voltage I_q) / supply_voltage with the PWM duty v / supply_voltage (eta_d v i while braking returns power: negative when it exceeds the quiescent draw)" causality="output" variability="continuous">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- Index 33 -->
    <ScalarVariable name="hover_voltage" valueReference="28" description="Steady terminal voltage of this motor at its rotor&apos;s hover speed (the preset&apos;s hover trim: level, at rest, in still air); 0 for a rotor that does not turn at hover or a preset that cannot hover" causality="calculatedParameter" variability="fixed">
      <Real unit="V"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies="24 25" dependenciesKind="dependent dependent"/>
      <Unknown index="29" dependencies="24 25" dependenciesKind="dependent dependent"/>
      <Unknown index="30" dependencies="26" dependenciesKind="dependent"/>
      <Unknown index="31" dependencies="24 25" dependenciesKind="dependent dependent"/>
      <Unknown index="32" dependencies="24 25" dependenciesKind="dependent dependent"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Battery_six_motor" guid="{53d54ef6-afd4-f355-4848-aeb23ecc20cc}" description="LiPo battery: open-circuit voltage from state of charge, internal resistance, capacity; sums up to six motor currents" author="multirotor-fmu developers" version="0.1.0" license="MIT OR Apache-2.0" generationTool="fmi-export 0.1.0" generationDateAndTime="2026-01-01T00:00:00Z" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Battery_six_motor" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="A.h">
      <BaseUnit s="1" A="1" factor="3600"/>
    </Unit>
    <Unit name="Ohm">
      <BaseUnit kg="1" m="2" s="-3" A="-2"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="A">
      <BaseUnit A="1"/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Messages with status fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages with status fmi2Discard"/>
    <Category name="logStatusError" description="Messages with status fmi2Error (always reported)"/>
    <Category name="logStatusFatal" description="Messages with status fmi2Fatal (always reported)"/>
    <Category name="logCalls" description="Every FMI function call with its arguments"/>
    <Category name="logAll" description="Enables all categories"/>
    <Category name="logModel" description="Model events: battery empty"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="60" stepSize="0.001"/>
  <ModelVariables>
    <!-- Index 1 -->
    <ScalarVariable name="preset" valueReference="14" description="Preset whose battery gives the defaults (a name from resources/presets/ or a path); its open-circuit voltage table is used" causality="parameter" variability="fixed">
      <String start="six-motor"/>
    </ScalarVariable>
    <!-- Index 2 -->
    <ScalarVariable name="capacity" valueReference="0" description="Rated capacity" causality="parameter" variability="fixed">
      <Real unit="A.h" min="0" start="0.5"/>
    </ScalarVariable>
    <!-- Index 3 -->
    <ScalarVariable name="internal_resistance" valueReference="1" description="Internal resistance of the pack" causality="parameter" variability="fixed">
      <Real unit="Ohm" min="0" start="0.12"/>
    </ScalarVariable>
    <!-- Index 4 -->
    <ScalarVariable name="cells" valueReference="13" description="Cells in series" causality="parameter" variability="fixed">
      <Integer min="1" start="1"/>
    </ScalarVariable>
    <!-- Index 5 -->
    <ScalarVariable name="initial_state_of_charge" valueReference="2" description="State of charge at the start" causality="parameter" variability="fixed">
      <Real unit="1" min="0" max="1" start="1"/>
    </ScalarVariable>
    <!-- Index 6 -->
    <ScalarVariable name="current_1" valueReference="3" description="Current drawn from the battery by the driver of motor 1 (its supply_current; negative while a synchronous driver brakes: the pack charges; 0 when unconnected)" causality="input" variability="continuous">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <!-- Index 7 -->
    <ScalarVariable name="current_2" valueReference="4" description="Current drawn from the battery by the driver of motor 2 (its supply_current; negative while a synchronous driver brakes: the pack charges; 0 when unconnected)" causality="input" variability="continuous">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <!-- Index 8 -->
    <ScalarVariable name="current_3" valueReference="5" description="Current drawn from the battery by the driver of motor 3 (its supply_current; negative while a synchronous driver brakes: the pack charges; 0 when unconnected)" causality="input" variability="continuous">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <!-- Index 9 -->
    <ScalarVariable name="current_4" valueReference="6" description="Current drawn from the battery by the driver of motor 4 (its supply_current; negative while a synchronous driver brakes: the pack charges; 0 when unconnected)" causality="input" variability="continuous">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <!-- Index 10 -->
    <ScalarVariable name="current_5" valueReference="7" description="Current drawn from the battery by the driver of motor 5 (its supply_current; negative while a synchronous driver brakes: the pack charges; 0 when unconnected)" causality="input" variability="continuous">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <!-- Index 11 -->
    <ScalarVariable name="current_6" valueReference="8" description="Current drawn from the battery by the driver of motor 6 (its supply_current; negative while a synchronous driver brakes: the pack charges; 0 when unconnected)" causality="input" variability="continuous">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <!-- Index 12 -->
    <ScalarVariable name="voltage" valueReference="9" description="Terminal voltage OCV(soc) - R_int i, i the mean of the currents held during the last two steps (stable with saturated motor drivers)" causality="output" variability="continuous">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- Index 13 -->
    <ScalarVariable name="state_of_charge" valueReference="10" description="Remaining charge over capacity" causality="output" variability="continuous">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- Index 14 -->
    <ScalarVariable name="total_current" valueReference="11" description="Sum of the current inputs" causality="output" variability="continuous">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- Index 15 -->
    <ScalarVariable name="energy_drawn" valueReference="12" description="Energy delivered at the terminals since the start" causality="output" variability="continuous">
      <Real unit="J"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies="6 7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="15" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

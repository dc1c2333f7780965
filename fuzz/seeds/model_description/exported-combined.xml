<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="compact-combined" guid="{5aac20c6-a832-7980-4764-396a1883a283}" description="capsimo reference plant compact-combined: a dynamic HEV model behind the capsimo plant contract" generationTool="capsimo 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="capsimo_fmu_slave" canHandleVariableCommunicationStepSize="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="K/s"><BaseUnit K="1" s="-1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit>
    <Unit name="kg/s"><BaseUnit kg="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u_ice" valueReference="0" causality="input" variability="discrete" description="enable the engine (u_ICE)"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="u_em1" valueReference="1" causality="input" variability="discrete" description="enable EM1 (u_EM1)"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="u_em2" valueReference="2" causality="input" variability="discrete" description="enable EM2 (u_EM2)"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="u_brk" valueReference="3" causality="input" variability="discrete" description="enable the friction brakes (u_brk)"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="F_load" valueReference="0" causality="input" variability="continuous" description="extra load force at the wheels, positive opposes motion"><Real unit="N" start="0.0"/></ScalarVariable>
    <ScalarVariable name="tau_load" valueReference="1" causality="input" variability="continuous" description="extra load torque on the shaft EM1-transmission"><Real unit="N.m" start="0.0"/></ScalarVariable>
    <ScalarVariable name="soc_ext" valueReference="2" causality="input" variability="continuous" description="external rate added to d soc/dt"><Real unit="1/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="T_ext" valueReference="3" causality="input" variability="continuous" description="external rate added to the coolant dT/dt"><Real unit="K/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="gear_hold" valueReference="0" causality="input" variability="discrete" description="hold this gear (0 = neutral), -1 = own shift logic"><Integer start="-1"/></ScalarVariable>
    <ScalarVariable name="v_dem" valueReference="4" causality="input" variability="continuous" description="demanded vehicle speed"><Real unit="m/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="slope" valueReference="5" causality="input" variability="continuous" description="road slope, positive uphill"><Real unit="rad" start="0.0"/></ScalarVariable>
    <ScalarVariable name="ice_torque_set" valueReference="4" causality="input" variability="discrete" description="command the engine torque"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="ice_torque_cmd" valueReference="6" causality="input" variability="continuous" description="engine torque command"><Real unit="N.m" start="0.0"/></ScalarVariable>
    <ScalarVariable name="em2_force_set" valueReference="5" causality="input" variability="discrete" description="command the EM2 force"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="em2_force_cmd" valueReference="7" causality="input" variability="continuous" description="EM2 wheel force command"><Real unit="N" start="0.0"/></ScalarVariable>
    <ScalarVariable name="shaft_speed_set" valueReference="6" causality="input" variability="discrete" description="command the series-mode shaft speed"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="shaft_speed_cmd" valueReference="8" causality="input" variability="continuous" description="series-mode shaft speed command"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="engine_on_set" valueReference="7" causality="input" variability="discrete" description="command engine on/off"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="engine_on_cmd" valueReference="8" causality="input" variability="discrete" description="engine on (true) or off"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="soc0" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="initial state of charge"><Real start="0.5"/></ScalarVariable>
    <ScalarVariable name="T0" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="initial coolant temperature"><Real unit="degC" start="20.0"/></ScalarVariable>
    <ScalarVariable name="v0" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="initial vehicle speed"><Real unit="m/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="soc" valueReference="20" causality="output" variability="continuous" description="battery state of charge"><Real/></ScalarVariable>
    <ScalarVariable name="dsoc_dt" valueReference="21" causality="output" variability="continuous" description="d soc/dt including soc_ext"><Real unit="1/s"/></ScalarVariable>
    <ScalarVariable name="T" valueReference="22" causality="output" variability="continuous" description="coolant temperature"><Real unit="degC"/></ScalarVariable>
    <ScalarVariable name="dT_dt" valueReference="23" causality="output" variability="continuous" description="coolant dT/dt including T_ext"><Real unit="K/s"/></ScalarVariable>
    <ScalarVariable name="gear" valueReference="20" causality="output" variability="discrete" description="engaged gear, 0 = neutral"><Integer/></ScalarVariable>
    <ScalarVariable name="fuel_flow" valueReference="24" causality="output" variability="continuous" description="fuel mass flow"><Real unit="kg/s"/></ScalarVariable>
    <ScalarVariable name="v_veh" valueReference="25" causality="output" variability="continuous" description="vehicle speed"><Real unit="m/s"/></ScalarVariable>
    <ScalarVariable name="F_veh" valueReference="26" causality="output" variability="continuous" description="traction force at the wheels (F_trn + F_EM2 + F_brk)"><Real unit="N"/></ScalarVariable>
    <ScalarVariable name="tau_s" valueReference="27" causality="output" variability="continuous" description="torque of the shaft EM1-transmission"><Real unit="N.m"/></ScalarVariable>
    <ScalarVariable name="omega_s" valueReference="28" causality="output" variability="continuous" description="speed of the shaft EM1-transmission"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="nox_flow" valueReference="29" causality="output" variability="continuous" description="engine-out NOx mass flow (0 when the plant file has no [engine.emissions])"><Real unit="kg/s"/></ScalarVariable>
    <ScalarVariable name="hc_flow" valueReference="30" causality="output" variability="continuous" description="engine-out HC mass flow (0 when the plant file has no [engine.emissions])"><Real unit="kg/s"/></ScalarVariable>
    <ScalarVariable name="co_flow" valueReference="31" causality="output" variability="continuous" description="engine-out CO mass flow (0 when the plant file has no [engine.emissions])"><Real unit="kg/s"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

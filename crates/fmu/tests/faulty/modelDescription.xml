<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="faulty" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}" generationTool="faulty_fmu.c (capsimo test suite)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="faulty" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="u_ice" valueReference="0" causality="input" variability="discrete"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="u_em1" valueReference="1" causality="input" variability="discrete"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="u_brk" valueReference="2" causality="input" variability="discrete"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="F_load" valueReference="3" causality="input"><Real start="0" unit="N"/></ScalarVariable>
    <ScalarVariable name="tau_load" valueReference="4" causality="input"><Real start="0" unit="N.m"/></ScalarVariable>
    <ScalarVariable name="soc_ext" valueReference="5" causality="input"><Real start="0" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="T_ext" valueReference="6" causality="input"><Real start="0" unit="K/s"/></ScalarVariable>
    <ScalarVariable name="gear_hold" valueReference="7" causality="input" variability="discrete"><Real start="-1"/></ScalarVariable>
    <ScalarVariable name="v_dem" valueReference="8" causality="input"><Real start="0" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="soc0" valueReference="9" causality="parameter" variability="fixed"><Real start="0.5"/></ScalarVariable>
    <ScalarVariable name="T0" valueReference="10" causality="parameter" variability="fixed"><Real start="90"/></ScalarVariable>
    <ScalarVariable name="v0" valueReference="11" causality="parameter" variability="fixed"><Real start="0" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="soc" valueReference="12" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="dsoc_dt" valueReference="13" causality="output"><Real unit="1/s"/></ScalarVariable>
    <ScalarVariable name="T" valueReference="14" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="dT_dt" valueReference="15" causality="output"><Real unit="K/s"/></ScalarVariable>
    <ScalarVariable name="gear" valueReference="16" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="fuel_flow" valueReference="17" causality="output"><Real unit="kg/s"/></ScalarVariable>
    <ScalarVariable name="v_veh" valueReference="18" causality="output"><Real unit="m/s"/></ScalarVariable>
    <ScalarVariable name="F_veh" valueReference="19" causality="output"><Real unit="N"/></ScalarVariable>
    <ScalarVariable name="tau_s" valueReference="20" causality="output"><Real unit="N.m"/></ScalarVariable>
    <ScalarVariable name="omega_s" valueReference="21" causality="output"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="fault_time" valueReference="22" causality="parameter" variability="fixed"><Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="fault" valueReference="0" causality="parameter" variability="fixed"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>

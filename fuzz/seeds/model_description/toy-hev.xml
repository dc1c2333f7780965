<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ToyHev" guid="b9852780-f981-11f1-96f8-02fc00000001" generationTool="PythonFMU 0.7.0" generationDateAndTime="2026-12-16T18:51:38+00:00" variableNamingConvention="structured" description="Toy parallel HEV (point mass, 5 gears, ICE + EM1, battery, coolant)" author="capsimo tests">
	<CoSimulation needsExecutionTool="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="false" canSerializeFMUstate="false" modelIdentifier="ToyHev" canNotUseMemoryManagementFunctions="true"/>
	<LogCategories>
		<Category name="logStatusWarning" description="Log messages with fmi2Warning status."/>
		<Category name="logStatusDiscard" description="Log messages with fmi2Discard status."/>
		<Category name="logStatusError" description="Log messages with fmi2Error status."/>
		<Category name="logStatusFatal" description="Log messages with fmi2Fatal status."/>
		<Category name="logAll" description="Log all messages."/>
	</LogCategories>
	<ModelVariables>
		<ScalarVariable name="ice_on" valueReference="0" causality="input" variability="discrete">
			<Boolean start="true"/>
		</ScalarVariable>
		<ScalarVariable name="em1_on" valueReference="1" causality="input" variability="discrete">
			<Boolean start="true"/>
		</ScalarVariable>
		<ScalarVariable name="brake_on" valueReference="2" causality="input" variability="discrete">
			<Boolean start="true"/>
		</ScalarVariable>
		<ScalarVariable name="load_force" valueReference="3" causality="input">
			<Real start="0"/>
		</ScalarVariable>
		<ScalarVariable name="load_torque" valueReference="4" causality="input">
			<Real start="0"/>
		</ScalarVariable>
		<ScalarVariable name="soc_rate_ext" valueReference="5" causality="input">
			<Real start="0"/>
		</ScalarVariable>
		<ScalarVariable name="heat_rate_ext" valueReference="6" causality="input">
			<Real start="0"/>
		</ScalarVariable>
		<ScalarVariable name="speed_demand" valueReference="7" causality="input">
			<Real start="0"/>
		</ScalarVariable>
		<ScalarVariable name="hold_gear" valueReference="8" causality="input" variability="discrete">
			<Integer start="-1"/>
		</ScalarVariable>
		<ScalarVariable name="soc_start" valueReference="9" causality="parameter" variability="tunable">
			<Real start="0.5"/>
		</ScalarVariable>
		<ScalarVariable name="temp_start" valueReference="10" causality="parameter" variability="tunable">
			<Real start="293.15"/>
		</ScalarVariable>
		<ScalarVariable name="speed_start" valueReference="11" causality="parameter" variability="tunable">
			<Real start="0"/>
		</ScalarVariable>
		<ScalarVariable name="soc" valueReference="12" causality="output">
			<Real/>
		</ScalarVariable>
		<ScalarVariable name="soc_der" valueReference="13" causality="output">
			<Real/>
		</ScalarVariable>
		<ScalarVariable name="temp" valueReference="14" causality="output">
			<Real/>
		</ScalarVariable>
		<ScalarVariable name="temp_der" valueReference="15" causality="output">
			<Real/>
		</ScalarVariable>
		<ScalarVariable name="fuel" valueReference="16" causality="output">
			<Real/>
		</ScalarVariable>
		<ScalarVariable name="speed" valueReference="17" causality="output">
			<Real/>
		</ScalarVariable>
		<ScalarVariable name="force" valueReference="18" causality="output">
			<Real/>
		</ScalarVariable>
		<ScalarVariable name="shaft_torque" valueReference="19" causality="output">
			<Real/>
		</ScalarVariable>
		<ScalarVariable name="shaft_speed" valueReference="20" causality="output">
			<Real/>
		</ScalarVariable>
		<ScalarVariable name="gear" valueReference="21" causality="output" variability="discrete">
			<Integer/>
		</ScalarVariable>
	</ModelVariables>
	<ModelStructure>
		<Outputs>
			<Unknown index="13"/>
			<Unknown index="14"/>
			<Unknown index="15"/>
			<Unknown index="16"/>
			<Unknown index="17"/>
			<Unknown index="18"/>
			<Unknown index="19"/>
			<Unknown index="20"/>
			<Unknown index="21"/>
			<Unknown index="22"/>
		</Outputs>
	</ModelStructure>
</fmiModelDescription>

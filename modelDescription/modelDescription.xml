<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="GearedDrivetrain" guid="{896966c6-3297-5cfe-b334-cfa33be67842}" description="Finite-element multi-shaft helical-geared drivetrain, speed drive (input speed imposed, torque reacted by the generator support): Paper two-shaft helical-geared drivetrain (SPEC section 8)" generationTool="drivetrain 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="GearedDrivetrain" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="um" factor="1000000"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
      <DisplayUnit name="kN" factor="0.001"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N/m">
      <BaseUnit kg="1" s="-2"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="kg.m">
      <BaseUnit kg="1" m="1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="N.m/rad">
      <BaseUnit kg="1" m="2" s="-2" rad="-1"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Operating point changes, factorisations and held journal coefficients"/>
    <Category name="logStatusWarning" description="Calls that return fmi2Warning"/>
    <Category name="logStatusError" description="Calls that return fmi2Error, with the reason"/>
    <Category name="logStatusFatal" description="Calls that return fmi2Fatal"/>
    <Category name="logCalls" description="Every fmi2 function call"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.005"/>
  <ModelVariables>
    <ScalarVariable name="input_speed" valueReference="0" description="Input shaft speed (held over a communication step)" causality="input" variability="continuous">
      <Real unit="rad/s" start="100"/>
    </ScalarVariable>
    <ScalarVariable name="input_torque" valueReference="1" description="Input torque on the input node, reacted by the generator support" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_model" valueReference="2" description="Bearing model for all bearings: 1 roller (linear), 2 short journal" causality="parameter" variability="fixed" initial="exact">
      <Integer start="1" min="1" max="2"/>
    </ScalarVariable>
    <ScalarVariable name="mesh_stiffness_model" valueReference="3" description="Mesh stiffness: 1 Cai time-varying, 2 constant mean" causality="parameter" variability="fixed" initial="exact">
      <Integer start="1" min="1" max="2"/>
    </ScalarVariable>
    <ScalarVariable name="newmark_step" valueReference="4" description="Internal integration step" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="2.5e-6"/>
    </ScalarVariable>
    <ScalarVariable name="integrator_rho_inf" valueReference="5" description="Internal integrator: 1 Newmark average acceleration (default); below 1 generalized-alpha with this spectral radius at infinite frequency, in [0, 1], damping the modes the step cannot resolve (full order only)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="check_dt" valueReference="6" description="Time-step self-check window: 0 off (default); T &gt; 0: over the first T seconds a second run at newmark_step/2 goes alongside (three times the stepping), and at its end each output&apos;s change below and above 1.5 x the highest mesh frequency and at each 1x and mesh line is logged under logEvents, with a Warning for a band below changing by more than 1 % (full order; communication steps whole multiples of newmark_step)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="unbalance_disk_n1" valueReference="7" description="Unbalance m*e of the body on node 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="unbalance_disk_n56" valueReference="8" description="Unbalance m*e of the body on node 56" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m" start="0.00025"/>
    </ScalarVariable>
    <ScalarVariable name="gravity" valueReference="9" description="Gravitational acceleration along -Y" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="generator_stiffness" valueReference="10" description="Torsional stiffness to ground at node 56" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" start="100000"/>
    </ScalarVariable>
    <ScalarVariable name="generator_damping" valueReference="11" description="Torsional damping to ground at node 56" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" start="50"/>
    </ScalarVariable>
    <ScalarVariable name="start_at_equilibrium" valueReference="12" description="Start from the static equilibrium plus the steady unbalance response (false: from rest)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="journal_min_speed" valueReference="13" description="Below this shaft speed journal coefficients are held at it" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="max_internal_steps" valueReference="14" description="Most internal Newmark steps one communication step may take; a longer step is refused with fmi2Error (bounds the work of one call)" causality="parameter" variability="fixed" initial="exact">
      <Integer start="1000000" min="1" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="reduced_modes" valueReference="15" description="Integrator: 0 full order (default); N &gt; 0 the modal-reduced integrator with the lowest N modes plus load-dependent Ritz vectors (the static responses to every mesh term, the torques, gravity and the unbalances, and, in the torque drive, two levels of their damping-driven corrections), basis built at the start&apos;s operating point; any number of meshes and planetary stages, either drive, not backlash; its cut-off is logged under logEvents. Mesh-force fluctuations above the basis need the full order" causality="parameter" variability="fixed" initial="exact">
      <Integer start="0" min="0" max="500000"/>
    </ScalarVariable>
    <ScalarVariable name="model_file" valueReference="16" description="Model JSON file; empty = the packaged resource" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n3.x" valueReference="17" description="x of the node from the bearing centre (static part included)" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n3.y" valueReference="18" description="y of the node from the bearing centre (static part included)" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n3.fx" valueReference="19" description="x force of the bearing on the shaft" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n3.fy" valueReference="20" description="y force of the bearing on the shaft" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n3.r_max" valueReference="21" description="max radial distance from the bearing centre over the internal steps of the last communication step" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n27.x" valueReference="22" description="x of the node from the bearing centre (static part included)" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n27.y" valueReference="23" description="y of the node from the bearing centre (static part included)" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n27.fx" valueReference="24" description="x force of the bearing on the shaft" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n27.fy" valueReference="25" description="y force of the bearing on the shaft" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n27.r_max" valueReference="26" description="max radial distance from the bearing centre over the internal steps of the last communication step" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n30.x" valueReference="27" description="x of the node from the bearing centre (static part included)" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n30.y" valueReference="28" description="y of the node from the bearing centre (static part included)" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n30.fx" valueReference="29" description="x force of the bearing on the shaft" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n30.fy" valueReference="30" description="y force of the bearing on the shaft" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n30.r_max" valueReference="31" description="max radial distance from the bearing centre over the internal steps of the last communication step" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n54.x" valueReference="32" description="x of the node from the bearing centre (static part included)" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n54.y" valueReference="33" description="y of the node from the bearing centre (static part included)" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n54.fx" valueReference="34" description="x force of the bearing on the shaft" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n54.fy" valueReference="35" description="y force of the bearing on the shaft" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="bearing_n54.r_max" valueReference="36" description="max radial distance from the bearing centre over the internal steps of the last communication step" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="gear_n23.x" valueReference="37" description="x of the gear node" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="gear_n23.y" valueReference="38" description="y of the gear node" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="gear_n23.theta_z" valueReference="39" description="torsional deflection relative to the spinning frame" causality="output" variability="continuous">
      <Real unit="rad" nominal="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="gear_n34.x" valueReference="40" description="x of the gear node" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="gear_n34.y" valueReference="41" description="y of the gear node" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="gear_n34.theta_z" valueReference="42" description="torsional deflection relative to the spinning frame" causality="output" variability="continuous">
      <Real unit="rad" nominal="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="mesh.deflection" valueReference="43" description="mesh deflection h&apos;q along the tooth normal, static part included" causality="output" variability="continuous">
      <Real unit="m" displayUnit="um" nominal="1e-5"/>
    </ScalarVariable>
    <ScalarVariable name="mesh.force" valueReference="44" description="mesh force k(t) h&apos;q, positive in compression" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="mesh.stiffness" valueReference="45" description="mesh stiffness k(t)" causality="output" variability="continuous">
      <Real unit="N/m"/>
    </ScalarVariable>
    <ScalarVariable name="mesh.force_rms" valueReference="46" description="RMS of the mesh force over the internal steps of the last communication step" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="mesh.force_max" valueReference="47" description="max of the mesh force over the internal steps of the last communication step" causality="output" variability="continuous">
      <Real unit="N" displayUnit="kN"/>
    </ScalarVariable>
    <ScalarVariable name="output_speed" valueReference="48" description="Speed of node 56 (signed): its shaft&apos;s ratio times the input shaft&apos;s reference speed plus its torsional velocity" causality="output" variability="continuous">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <ScalarVariable name="input_shaft_torque" valueReference="49" description="Torque in the input shaft&apos;s element next to node 1 (elastic plus damping), positive transmitting drive torque into the train" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="generator_shaft_torque" valueReference="50" description="Torque in the shaft element next to the generator node 56 (elastic plus damping), positive driving the generator" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="generator_torque" valueReference="51" description="Reaction torque of the generator support, positive opposing the generator shaft&apos;s rotation" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="25" dependencies=""/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies=""/>
      <Unknown index="41" dependencies=""/>
      <Unknown index="42" dependencies=""/>
      <Unknown index="43" dependencies=""/>
      <Unknown index="44" dependencies=""/>
      <Unknown index="45" dependencies=""/>
      <Unknown index="46" dependencies=""/>
      <Unknown index="47" dependencies=""/>
      <Unknown index="48" dependencies=""/>
      <Unknown index="49" dependencies=""/>
      <Unknown index="50" dependencies=""/>
      <Unknown index="51" dependencies=""/>
      <Unknown index="52" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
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
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

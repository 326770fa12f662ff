<?xml version="1.0" encoding="UTF-8"?>
<!-- The single source of the FlexibleArm interface. build.rs computes the guid from this text,
     checks ModelStructure against ModelVariables, and generates the Rust value references. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="FlexibleArm"
  guid="@GUID@"
  description="One-link flexible arm in the horizontal plane (Lagrange assumed modes, two modes), driven by a hub torque; Model Exchange and Co-Simulation, with exact directional derivatives"
  generationTool="flexarm-fmu"
  author="flexarm-fmu contributors"
  version="0.1.0"
  copyright="Copyright (c) 2026 flexarm-fmu contributors"
  license="MIT (see LICENSE in the source repository)"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <ModelExchange
    modelIdentifier="FlexibleArm"
    needsExecutionTool="false"
    completedIntegratorStepNotNeeded="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>

  <CoSimulation
    modelIdentifier="FlexibleArm"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/><DisplayUnit name="deg/s" factor="57.29577951308232"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad/s2"><BaseUnit s="-2" rad="1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m2"><BaseUnit kg="1" m="3" s="-2"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg.m2/s"><BaseUnit kg="1" m="2" s="-1"/></Unit>
  </UnitDefinitions>


  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusDiscard" description="Rejected input values and integration steps that stopped short"/>
    <Category name="logStatusError" description="Errors: broken rules of the FMI standard, bad parameters"/>
    <Category name="logStatusFatal" description="Fatal errors"/>
    <Category name="logCalls" description="Every call of an FMI function"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="5" tolerance="1e-6" stepSize="1e-3"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous" description="Simulation time">
      <Real unit="s"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="torque" valueReference="1" causality="input" variability="continuous" description="Hub torque T, held over each communication step">
      <Real unit="N.m" start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="theta" valueReference="10" causality="output" variability="continuous" initial="calculated" description="Joint angle (continuous state)">
      <Real unit="rad" displayUnit="deg" nominal="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="theta_dot" valueReference="11" causality="output" variability="continuous" initial="calculated" description="Joint angular velocity (continuous state)">
      <Real unit="rad/s" nominal="1"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="delta[1]" valueReference="12" causality="output" variability="continuous" initial="calculated" description="First modal deflection delta_1 (continuous state)">
      <Real unit="m" nominal="1e-4"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="delta[2]" valueReference="13" causality="output" variability="continuous" initial="calculated" description="Second modal deflection delta_2 (continuous state)">
      <Real unit="m" nominal="1e-4"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="delta_dot[1]" valueReference="14" causality="output" variability="continuous" initial="calculated" description="Rate of the first modal deflection (continuous state)">
      <Real unit="m/s" nominal="1e-4"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="delta_dot[2]" valueReference="15" causality="output" variability="continuous" initial="calculated" description="Rate of the second modal deflection (continuous state)">
      <Real unit="m/s" nominal="1e-4"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="tip_x" valueReference="16" causality="output" variability="continuous" initial="calculated" description="Tip position along X0 (base frame): L cos(theta) - w(L) sin(theta)">
      <Real unit="m"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="tip_y" valueReference="17" causality="output" variability="continuous" initial="calculated" description="Tip position along Y0 (base frame): L sin(theta) + w(L) cos(theta)">
      <Real unit="m"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="tip_deflection" valueReference="18" causality="output" variability="continuous" initial="calculated" description="Tip deflection w(L) = sum_j phi_j(L) delta_j, in the rotating frame">
      <Real unit="m"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="energy" valueReference="30" causality="local" variability="continuous" initial="calculated" description="Kinetic plus elastic energy of the integrated equations">
      <Real unit="J"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="angular_momentum" valueReference="31" causality="local" variability="continuous" initial="calculated" description="Angular momentum about the hub (its rate is the torque)">
      <Real unit="kg.m2/s"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="J_h" valueReference="100" causality="parameter" variability="fixed" description="Joint (hub) inertia, >= 0">
      <Real unit="kg.m2" start="2" min="0"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="m_beam" valueReference="101" causality="parameter" variability="fixed" description="Beam mass, > 0">
      <Real unit="kg" start="0.2" min="0"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="m_payload" valueReference="102" causality="parameter" variability="fixed" description="Payload (tip) mass M_p, >= 0">
      <Real unit="kg" start="0.1" min="0"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="J_payload" valueReference="103" causality="parameter" variability="fixed" description="Payload (tip) inertia J_p, >= 0">
      <Real unit="kg.m2" start="0.001" min="0"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="L" valueReference="104" causality="parameter" variability="fixed" description="Beam length, > 0">
      <Real unit="m" start="1.2" min="0"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="EI" valueReference="105" causality="parameter" variability="fixed" description="Flexural rigidity, > 0">
      <Real unit="N.m2" start="60" min="0"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="a[1]" valueReference="106" causality="parameter" variability="fixed" description="Eigenvalue of the first mode shape (A.1)">
      <Real start="1.42" min="0" max="30"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="a[2]" valueReference="107" causality="parameter" variability="fixed" description="Eigenvalue of the second mode shape (A.1)">
      <Real start="4.11" min="0" max="30"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="theta_start" valueReference="108" causality="parameter" variability="fixed" description="Initial joint angle">
      <Real unit="rad" displayUnit="deg" start="0"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="theta_dot_start" valueReference="109" causality="parameter" variability="fixed" description="Initial joint angular velocity">
      <Real unit="rad/s" start="0"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="model" valueReference="110" causality="parameter" variability="fixed" description="Equations of motion: 1 = paper (the paper's equations: M independent of delta, g1 = 0, diagonal K, g2 of (A.14)-(A.15)); 2 = full (the whole assumed-modes Lagrangian, conserves energy). An Integer, not an Enumeration, so that every co-simulation engine can set it">
      <Integer start="2" min="1" max="2"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="der(theta)" valueReference="40" causality="local" variability="continuous" initial="calculated" description="Rate of theta (equals theta_dot)">
      <Real unit="rad/s" derivative="3"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="der(delta[1])" valueReference="41" causality="local" variability="continuous" initial="calculated" description="Rate of delta[1] (equals delta_dot[1])">
      <Real unit="m/s" derivative="5"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="der(delta[2])" valueReference="42" causality="local" variability="continuous" initial="calculated" description="Rate of delta[2] (equals delta_dot[2])">
      <Real unit="m/s" derivative="6"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="der(theta_dot)" valueReference="43" causality="local" variability="continuous" initial="calculated" description="Joint angular acceleration, from the equations of motion">
      <Real unit="rad/s2" derivative="4"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="der(delta_dot[1])" valueReference="44" causality="local" variability="continuous" initial="calculated" description="Acceleration of delta[1], from the equations of motion">
      <Real unit="m/s2" derivative="7"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="der(delta_dot[2])" valueReference="45" causality="local" variability="continuous" initial="calculated" description="Acceleration of delta[2], from the equations of motion">
      <Real unit="m/s2" derivative="8"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="tip_velocity" valueReference="19" causality="output" variability="continuous" initial="calculated" description="Transverse tip velocity in the base frame: the tip's inertial velocity along e_t = (-sin theta, cos theta), L theta_dot + sum_j phi_j(1) delta_dot_j">
      <Real unit="m/s"/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="tip_acceleration" valueReference="20" causality="output" variability="continuous" initial="calculated" description="Transverse tip acceleration in the base frame (what an accelerometer on the tip, across the beam, reads without gravity): L theta_ddot + w_tt(L) - theta_dot^2 w(L); depends on the torque directly">
      <Real unit="m/s2"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="g" valueReference="111" causality="parameter" variability="fixed" description="Gravity in the plane of motion; 0: a horizontal plane (the paper's); nonzero: a vertical plane, theta measured from the horizontal, positive upward">
      <Real unit="m/s2" start="0"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="geometric_stiffening" valueReference="112" causality="parameter" variability="fixed" description="The foreshortening (centrifugal stiffening) term of the rotating beam, both models">
      <Boolean start="false"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="zeta[1]" valueReference="113" causality="parameter" variability="fixed" description="Modal damping ratio of the first clamped mode (hub held), >= 0">
      <Real start="0" min="0"/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="zeta[2]" valueReference="114" causality="parameter" variability="fixed" description="Modal damping ratio of the second clamped mode, >= 0">
      <Real start="0" min="0"/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="delta_start[1]" valueReference="115" causality="parameter" variability="fixed" description="Initial first modal deflection">
      <Real unit="m" start="0"/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="delta_start[2]" valueReference="116" causality="parameter" variability="fixed" description="Initial second modal deflection">
      <Real unit="m" start="0"/></ScalarVariable>
    <!-- 39 --><ScalarVariable name="delta_dot_start[1]" valueReference="117" causality="parameter" variability="fixed" description="Initial rate of the first modal deflection">
      <Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 40 --><ScalarVariable name="delta_dot_start[2]" valueReference="118" causality="parameter" variability="fixed" description="Initial rate of the second modal deflection">
      <Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 41 --><ScalarVariable name="mode_shapes" valueReference="119" causality="parameter" variability="fixed" description="Mode eigenvalues in use: 1 = given (a[j] as set); 2 = payload (the roots of the clamped-free beam's frequency equation with this arm's tip mass and tip inertia; a[j] is then not used). An Integer, like model and law">
      <Integer start="1" min="1" max="2"/></ScalarVariable>
    <!-- 42 --><ScalarVariable name="mode_eigenvalue[1]" valueReference="120" causality="calculatedParameter" variability="fixed" initial="calculated" description="The eigenvalue a_1 of (A.1) in use">
      <Real/></ScalarVariable>
    <!-- 43 --><ScalarVariable name="mode_eigenvalue[2]" valueReference="121" causality="calculatedParameter" variability="fixed" initial="calculated" description="The eigenvalue a_2 of (A.1) in use">
      <Real/></ScalarVariable>
    <!-- 44 --><ScalarVariable name="omega_clamped[1]" valueReference="122" causality="calculatedParameter" variability="fixed" initial="calculated" description="First natural frequency of the model with the hub held">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 45 --><ScalarVariable name="omega_clamped[2]" valueReference="123" causality="calculatedParameter" variability="fixed" initial="calculated" description="Second natural frequency of the model with the hub held">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 46 --><ScalarVariable name="omega_free[1]" valueReference="124" causality="calculatedParameter" variability="fixed" initial="calculated" description="First flexible natural frequency of the model with the hub free (inertia J_h), about rest">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 47 --><ScalarVariable name="omega_free[2]" valueReference="125" causality="calculatedParameter" variability="fixed" initial="calculated" description="Second flexible natural frequency of the model with the hub free, about rest">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 48 --><ScalarVariable name="tip_deflection_limit" valueReference="126" causality="parameter" variability="fixed" description="Hard validity limit on the tip deflection, as a fraction of L: a state with |w(L)| > tip_deflection_limit L is refused (fmi2DoStep and fmi2GetDerivatives return fmi2Discard naming it); finite and > 0. The soft limit (a logged warning) is 0.1 L">
      <Real start="0.5"/></ScalarVariable>
    <!-- 49 --><ScalarVariable name="hub_clamped" valueReference="127" causality="parameter" variability="fixed" description="The hub held at theta_start with theta_dot = 0 (the torque input is then taken by the clamp): the beam vibrates on a clamped root, at the omega_clamped[j]; hub_reaction_torque is the torque the clamp applies">
      <Boolean start="false"/></ScalarVariable>
    <!-- 50 --><ScalarVariable name="hub_reaction_torque" valueReference="21" causality="output" variability="continuous" initial="calculated" description="The torque the clamp applies to the hub with hub_clamped = true (beside the input torque, it holds theta_ddot = 0); 0 with the hub free">
      <Real unit="N.m"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="3"/>
      <Unknown index="4" dependencies="4"/>
      <Unknown index="5" dependencies="5"/>
      <Unknown index="6" dependencies="6"/>
      <Unknown index="7" dependencies="7"/>
      <Unknown index="8" dependencies="8"/>
      <Unknown index="9" dependencies="3 5 6"/>
      <Unknown index="10" dependencies="3 5 6"/>
      <Unknown index="11" dependencies="5 6"/>
      <Unknown index="31" dependencies="4 7 8"/>
      <Unknown index="32" dependencies="2 3 4 5 6 7 8"/>
      <Unknown index="50" dependencies="2 5 6 7 8"/>
    </Outputs>
    <Derivatives>
      <Unknown index="25" dependencies="4"/>
      <Unknown index="26" dependencies="7"/>
      <Unknown index="27" dependencies="8"/>
      <Unknown index="28" dependencies="2 3 4 5 6 7 8"/>
      <Unknown index="29" dependencies="2 3 4 5 6 7 8"/>
      <Unknown index="30" dependencies="2 3 4 5 6 7 8"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3" dependencies="22"/>
      <Unknown index="4" dependencies="23 49"/>
      <Unknown index="5" dependencies="37"/>
      <Unknown index="6" dependencies="38"/>
      <Unknown index="7" dependencies="39"/>
      <Unknown index="8" dependencies="40"/>
      <Unknown index="9" dependencies="15 16 17 18 20 21 22 37 38 41"/>
      <Unknown index="10" dependencies="15 16 17 18 20 21 22 37 38 41"/>
      <Unknown index="11" dependencies="15 16 17 18 20 21 37 38 41"/>
      <Unknown index="25" dependencies="23 49"/>
      <Unknown index="26" dependencies="39"/>
      <Unknown index="27" dependencies="40"/>
      <Unknown index="28" dependencies="2 14 15 16 17 18 19 20 21 22 23 24 33 34 35 36 37 38 39 40 41 49"/>
      <Unknown index="29" dependencies="2 14 15 16 17 18 19 20 21 22 23 24 33 34 35 36 37 38 39 40 41 49"/>
      <Unknown index="30" dependencies="2 14 15 16 17 18 19 20 21 22 23 24 33 34 35 36 37 38 39 40 41 49"/>
      <Unknown index="31" dependencies="15 16 17 18 20 21 23 39 40 41 49"/>
      <Unknown index="32" dependencies="2 14 15 16 17 18 19 20 21 22 23 24 33 34 35 36 37 38 39 40 41 49"/>
      <Unknown index="42" dependencies="15 16 17 18 20 41"/>
      <Unknown index="43" dependencies="15 16 17 18 21 41"/>
      <Unknown index="44" dependencies="15 16 17 18 19 20 21 24 41"/>
      <Unknown index="45" dependencies="15 16 17 18 19 20 21 24 41"/>
      <Unknown index="46" dependencies="14 15 16 17 18 19 20 21 24 41"/>
      <Unknown index="47" dependencies="14 15 16 17 18 19 20 21 24 41"/>
      <Unknown index="50" dependencies="2 15 16 17 18 19 20 21 22 24 33 34 35 36 37 38 39 40 41 49"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

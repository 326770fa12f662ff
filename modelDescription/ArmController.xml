<?xml version="1.0" encoding="UTF-8"?>
<!-- The single source of the ArmController interface. build.rs computes the guid from this text,
     checks ModelStructure against ModelVariables, and generates the Rust value references.
     Its inputs carry the FlexibleArm output names, so the two connect by name. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="ArmController"
  guid="@GUID@"
  description="Computed torque and composite (singular perturbation: slow computed torque + fast LQR) control of the one-link flexible arm"
  generationTool="flexarm-fmu"
  author="flexarm-fmu contributors"
  version="0.1.0"
  copyright="Copyright (c) 2026 flexarm-fmu contributors"
  license="MIT (see LICENSE in the source repository)"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <ModelExchange
    modelIdentifier="ArmController"
    needsExecutionTool="false"
    completedIntegratorStepNotNeeded="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>

  <CoSimulation
    modelIdentifier="ArmController"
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
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m2"><BaseUnit kg="1" m="3" s="-2"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg.m2/s"><BaseUnit kg="1" m="2" s="-1"/></Unit>
    <Unit name="rad/s2"><BaseUnit s="-2" rad="1"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="1/s2"><BaseUnit s="-2"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
  </UnitDefinitions>


  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusDiscard" description="Rejected input values"/>
    <Category name="logStatusError" description="Errors: broken rules of the FMI standard, bad parameters, a design that cannot work"/>
    <Category name="logStatusFatal" description="Fatal errors"/>
    <Category name="logCalls" description="Every call of an FMI function"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="5" stepSize="1e-3"/>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous" description="Simulation time">
      <Real unit="s"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="theta_ref" valueReference="1" causality="input" variability="continuous" description="Desired joint angle theta_d (start: the paper's 90 degree step)">
      <Real unit="rad" displayUnit="deg" start="1.5707963267948966"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="theta_ref_dot" valueReference="2" causality="input" variability="continuous" description="Desired joint rate">
      <Real unit="rad/s" start="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="theta_ref_ddot" valueReference="3" causality="input" variability="continuous" description="Desired joint acceleration">
      <Real unit="rad/s2" start="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="theta" valueReference="4" causality="input" variability="continuous" description="Measured joint angle (the plant's output of the same name)">
      <Real unit="rad" displayUnit="deg" start="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="theta_dot" valueReference="5" causality="input" variability="continuous" description="Measured joint rate">
      <Real unit="rad/s" start="0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="delta[1]" valueReference="6" causality="input" variability="continuous" description="Measured first modal deflection">
      <Real unit="m" start="0"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="delta[2]" valueReference="7" causality="input" variability="continuous" description="Measured second modal deflection">
      <Real unit="m" start="0"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="delta_dot[1]" valueReference="8" causality="input" variability="continuous" description="Measured rate of the first modal deflection">
      <Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="delta_dot[2]" valueReference="9" causality="input" variability="continuous" description="Measured rate of the second modal deflection">
      <Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="torque" valueReference="20" causality="output" variability="continuous" initial="calculated" description="Hub torque T of the selected law, a direct function of the inputs">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="torque_slow" valueReference="21" causality="local" variability="continuous" initial="calculated" description="Slow part T_bar (18) = computed torque (2)">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="torque_fast" valueReference="22" causality="local" variability="continuous" initial="calculated" description="Fast part T_f (20) of the composite law (0 under computed torque)">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="law" valueReference="100" causality="parameter" variability="fixed" description="Control law: 1 = computed_torque (the paper's eq. 2 on the rigid model); 2 = composite (eq. 17: slow computed torque plus fast LQR on the boundary layer). An Integer, not an Enumeration, so that every co-simulation engine can set it">
      <Integer start="2" min="1" max="2"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="k_p" valueReference="101" causality="parameter" variability="tunable" description="Position gain k_p (23), > 0; tunable: the design follows">
      <Real unit="1/s2" start="16"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="k_v" valueReference="102" causality="parameter" variability="tunable" description="Velocity gain k_v (23), > 0">
      <Real unit="1/s" start="8"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="q" valueReference="103" causality="parameter" variability="tunable" description="LQR state weight, Q = q I, > 0">
      <Real start="30"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="r" valueReference="104" causality="parameter" variability="tunable" description="LQR input weight, R = r, > 0">
      <Real start="5"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="J_h" valueReference="110" causality="parameter" variability="fixed" description="Plant model: Joint (hub) inertia, >= 0">
      <Real unit="kg.m2" start="2" min="0"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="m_beam" valueReference="111" causality="parameter" variability="fixed" description="Plant model: Beam mass, > 0">
      <Real unit="kg" start="0.2" min="0"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="m_payload" valueReference="112" causality="parameter" variability="fixed" description="Plant model: Payload (tip) mass M_p, >= 0">
      <Real unit="kg" start="0.1" min="0"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="J_payload" valueReference="113" causality="parameter" variability="fixed" description="Plant model: Payload (tip) inertia J_p, >= 0">
      <Real unit="kg.m2" start="0.001" min="0"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="L" valueReference="114" causality="parameter" variability="fixed" description="Plant model: Beam length, > 0">
      <Real unit="m" start="1.2" min="0"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="EI" valueReference="115" causality="parameter" variability="fixed" description="Plant model: Flexural rigidity, > 0">
      <Real unit="N.m2" start="60" min="0"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="a[1]" valueReference="116" causality="parameter" variability="fixed" description="Plant model: Eigenvalue of the first mode shape (A.1)">
      <Real start="1.42" min="0" max="30"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="a[2]" valueReference="117" causality="parameter" variability="fixed" description="Plant model: Eigenvalue of the second mode shape (A.1)">
      <Real start="4.11" min="0" max="30"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="k_pf[1]" valueReference="200" causality="calculatedParameter" variability="tunable" initial="calculated" description="Fast gain on eta1 of mode 1 (T_f = -(k_pf . eta1 + k_vf . eta2))">
      <Real/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="k_pf[2]" valueReference="201" causality="calculatedParameter" variability="tunable" initial="calculated" description="Fast gain on eta1 of mode 2">
      <Real/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="k_vf[1]" valueReference="202" causality="calculatedParameter" variability="tunable" initial="calculated" description="Fast gain on eta2 of mode 1">
      <Real/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="k_vf[2]" valueReference="203" causality="calculatedParameter" variability="tunable" initial="calculated" description="Fast gain on eta2 of mode 2">
      <Real/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="epsilon" valueReference="204" causality="calculatedParameter" variability="fixed" initial="calculated" description="Singular perturbation parameter sqrt(1/k), k the smallest spring constant">
      <Real/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="omega_clamped[1]" valueReference="205" causality="calculatedParameter" variability="fixed" initial="calculated" description="First clamped (hub fixed) frequency of the plant">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="omega_clamped[2]" valueReference="206" causality="calculatedParameter" variability="fixed" initial="calculated" description="Second clamped frequency of the plant">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="fast_pole_max" valueReference="207" causality="calculatedParameter" variability="tunable" initial="calculated" description="Magnitude of the fastest closed-loop pole of the boundary layer, in real time">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="g" valueReference="118" causality="parameter" variability="fixed" description="Plant model: gravity in the plane of motion (0: horizontal, the paper's); nonzero: the slow law compensates the weight and the quasi-steady deflection includes the sag">
      <Real unit="m/s2" start="0"/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="geometric_stiffening" valueReference="119" causality="parameter" variability="fixed" description="Plant model: the rotating beam's stiffening; true: the quasi-steady deflection uses the stiffness at the measured hub rate">
      <Boolean start="false"/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="zeta[1]" valueReference="120" causality="parameter" variability="fixed" description="Plant model: modal damping ratio of the first clamped mode, >= 0; the fast design includes it">
      <Real start="0" min="0"/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="zeta[2]" valueReference="121" causality="parameter" variability="fixed" description="Plant model: modal damping ratio of the second clamped mode, >= 0">
      <Real start="0" min="0"/></ScalarVariable>
    <!-- 39 --><ScalarVariable name="mode_shapes" valueReference="122" causality="parameter" variability="fixed" description="Plant model: mode eigenvalues in use: 1 = given (a[j] as set); 2 = payload (the clamped-free roots with the tip mass and inertia set), as the plant's parameter of the same name">
      <Integer start="1" min="1" max="2"/></ScalarVariable>
    <!-- 40 --><ScalarVariable name="model" valueReference="123" causality="parameter" variability="fixed" description="Plant model: the equations the design is made on, as the plant's parameter of the same name: 1 = paper (diagonal K); 2 = full (K with its couplings). An Integer, like law and mode_shapes">
      <Integer start="2" min="1" max="2"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="11" dependencies="2 3 4 5 6 7 8 9 10"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="11" dependencies="2 3 4 5 6 7 8 9 10 14 15 16 17 18 19 20 21 22 23 24 25 26 35 36 37 38 39 40"/>
      <Unknown index="27" dependencies="2 17 18 19 20 21 22 23 24 25 26 35 36 37 38 39 40"/>
      <Unknown index="28" dependencies="2 17 18 19 20 21 22 23 24 25 26 35 36 37 38 39 40"/>
      <Unknown index="29" dependencies="2 17 18 19 20 21 22 23 24 25 26 35 36 37 38 39 40"/>
      <Unknown index="30" dependencies="2 17 18 19 20 21 22 23 24 25 26 35 36 37 38 39 40"/>
      <Unknown index="31" dependencies="20 21 22 23 24 25 39"/>
      <Unknown index="32" dependencies="20 21 22 23 24 25 26 39 40"/>
      <Unknown index="33" dependencies="20 21 22 23 24 25 26 39 40"/>
      <Unknown index="34" dependencies="2 17 18 19 20 21 22 23 24 25 26 35 36 37 38 39 40"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>

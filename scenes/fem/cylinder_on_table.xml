<?xml version="1.0"?>
<!-- A soft cylinder (r 5 cm, height 10 cm, E 50 kPa) standing on the table, pressed down by a
     fingertip force of 5 N at its top centre, in quasi-static equilibrium (the paper's set-up).
     The fingertip holds the top centre laterally and a rim node along x: the table is
     frictionless. The table carries 5 N + the weight (contactForce). -->
<Node name="root" dt="0.01" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <CylinderGridTopology name="grid" n="7 7 9" radius="0.05" length="0.1"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="5e4" poissonRatio="0.45"
                              method="svd"/>
    <DiagonalMass name="mass" massDensity="1000"/>
    <!-- top centre: i = 3, j = 3, k = 8 -> 3 + 7 (3 + 7 8) = 416; rim (0, r, top): 437 -->
    <PartialFixedConstraint name="finger" indices="416" fixedDirections="1 1 0"/>
    <PartialFixedConstraint name="spin" indices="437" fixedDirections="1 0 0"/>
    <ConstantForceField name="push" indices="416" forces="0 0 -5"/>
    <PlaneContact name="table" normal="0 0 1" offset="0" stiffness="1e4"/>
    <StaticSolver name="newton" topology="@../grid" state="@dof" forceField="@elastic"
                  mass="@mass" partialConstraints="@finger @spin" forces="@push"
                  contact="@table"/>
  </Node>
</Node>

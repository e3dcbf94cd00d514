<?xml version="1.0"?>
<!-- A soft cylinder (r 5 cm, height 10 cm, E 50 kPa) standing on the table, pressed down by a
     fingertip force of 5 N at its top centre, in quasi-static equilibrium (the paper's set-up).
     The fingertip holds the top centre laterally and a rim node along x: the table is
     frictionless. The table carries 5 N + the weight (contactForce). -->
<Node name="root" dt="0.01" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="render"/>
  <!-- What `pliant run ... --snapshot out.png` draws: the surface coloured by displacement (mm),
       the table, from a camera in front. -->
  <Camera name="front" width="480" height="360" position="0.22 -0.28 0.16" lookAt="0 0 0.04"/>
  <VisualPlane point="0 0 0" normal="0 0 1" halfSize="0.12" cellSize="0.02"/>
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
    <!-- after the solver, which fills the state in its BwdInit: the colours are displacements
         from that initial state -->
    <VisualSurface state="@dof" triangles="@../grid.triangles" colorBy="displacement"
                   scalarScale="1000"/>
  </Node>
</Node>

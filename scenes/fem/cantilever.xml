<?xml version="1.0"?>
<!-- SOFA's cantilever.scn (tests/reference/sofa): 8x26x8 grid cut into 7350 tetrahedra,
     fixed at y = 0, sagging under gravity; implicit Euler, Rayleigh 0.1 / 0.1, CG 25
     iterations. After 1000 steps the corner node at rest (5, 40, 5) ends at SOFA's
     (4.59849967, 34.5572031, -22.6027094) to ~1e-5 (docs/fem.md). Units are SOFA's. -->
<Node name="root" dt="0.01" gravity="0 0 -9">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="render"/>
  <Camera name="side" width="480" height="360" position="110 20 -5" lookAt="0 20 -10"
          far="1000"/>
  <RegularGridTopology name="grid" n="8 26 8" min="-5 0 -5" max="5 40 5"/>
  <Node name="beam">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="1000" poissonRatio="0.4"
                              method="large"/>
    <DiagonalMass name="mass" massDensity="0.2"/>
    <BoxROI name="box" position="@../grid.position" box="-6 -1 -6 6 0.1 6"/>
    <FixedConstraint name="fixed" indices="@box.indices"/>
    <EulerImplicitSolver name="solver" topology="@../grid" state="@dof" forceField="@elastic"
                         mass="@mass" constraints="@fixed" rayleighStiffness="0.1"
                         rayleighMass="0.1" linearSolver="cg" iterations="25" tolerance="1e-9"
                         threshold="1e-9"/>
    <VisualSurface state="@dof" triangles="@../grid.triangles" colorBy="displacement"/>
  </Node>
</Node>

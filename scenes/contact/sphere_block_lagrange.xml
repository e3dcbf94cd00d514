<?xml version="1.0"?>
<!-- sphere_block.xml with Lagrange multipliers instead of the penalty: every contact within
     1 mm is a unilateral row, the forces solved by projected Gauss-Seidel on W = H K^-1 H^T
     until complementarity holds on the nonlinear gaps (no interpenetration).
     Hertz's half-space gives 4/3 E/(1 - nu^2) R^1/2 delta^3/2 = 0.046 N at 1 mm; this block,
     two contact radii deep, is stiffer (contact.contactForce in sphere_block.csv). -->
<Node name="root" dt="1" gravity="0 0 0">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="contact"/>
  <RequiredPlugin name="render"/>
  <Camera name="front" width="480" height="360" position="0.04 -0.05 0.012" lookAt="0 0 -0.004"/>
  <BoxMesh name="mesh" min="-0.02 -0.02 -0.02" max="0.02 0.02 0" elementSize="0.004"
           refinePoint="0 0 0" refineSize="0.0006" refineRadius="0.004" growth="0.3"/>
  <Node name="block">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="10000" poissonRatio="0.3" method="polar"/>
    <UniformMass name="mass" totalMass="0.03"/>
    <BoxROI name="base" position="@../mesh.position" box="-1 -1 -0.020001 1 1 -0.019999"/>
    <FixedConstraint name="fixed" indices="@base.indices"/>
    <!-- touching the top at time 0, 0.5 mm lower each step (the end of the step is solved) -->
    <SphereModel name="ball" radius="0.01" translation="0 0 0.01" velocity="0 0 -0.0005"/>
    <LagrangianContactResponse name="contact" topology="@../mesh" models="@ball"/>
    <ContactStaticSolver name="newton" topology="@../mesh" state="@dof" forceField="@fem"
                         mass="@mass" constraints="@fixed" responses="@contact"/>
    <VisualSurface state="@dof" triangles="@../mesh.triangles" colorBy="displacement"
                   scalarScale="1000"/>
    <VisualMarkers positions="@ball.origin" radius="0.01" color="0.7 0.72 0.75"/>
    <!-- the indentation's force and contact count, one row per step -->
    <FieldMonitor fields="ball.origin contact.contactForce contact.contacts contact.penetration"
                  file="sphere_block_lagrange.csv"/>
  </Node>
</Node>

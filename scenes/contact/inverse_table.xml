<?xml version="1.0"?>
<!-- The inverse problem with a unilateral table: a soft cylinder (R 2 cm, 6 cm tall, E 7.5 kPa,
     nu 0.45, 7.5 g) stands free on a frictionless table under its weight; a fingertip presses
     down on the centre of its top, and the QP chooses that force so that a point on the side
     bulges out to a target 0.8 mm beyond the rest radius. The table is not glued: its normal
     forces are unknowns of the same QP (LagrangianContactResponse rows, contact_qp.h), >= 0
     and complementary to the gaps, so the fingertip compresses the cylinder against it.
     Implicit Euler (dt 20 ms); at rest the table carries the weight plus the press.
     inverse_table.csv gets the force, the bulge and the table's force per step. -->
<Node name="root" dt="0.02" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="inverse"/>
  <RequiredPlugin name="contact"/>
  <RequiredPlugin name="render"/>
  <Camera name="side" width="480" height="360" position="0.07 -0.11 0.07" lookAt="0 0 0.025"
          background="0.93 0.95 0.98"/>
  <CylinderGridTopology name="grid" n="5 5 7" radius="0.02" length="0.06"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="7489" poissonRatio="0.45"
                              method="svd"/>
    <DiagonalMass name="mass" massDensity="100"/>
    <!-- the table: a box whose top face is z = 0, where the cylinder's base stands -->
    <BoxModel name="table" halfExtents="0.06 0.06 0.01" translation="0 0 -0.01"/>
    <!-- the free motion of a step falls g dt^2 = 4 mm into the table: maxPenetration above it -->
    <LagrangianContactResponse name="support" topology="@../grid" models="@table"
                               maxPenetration="0.01"/>
    <InverseFemSolver name="fem" topology="@../grid" state="@dof" forceField="@elastic"
                      mass="@mass" dynamics="implicitEuler" actuators="@/control/press"
                      effectors="@/control/bulge" contacts="@support"/>
    <VisualSurface state="@dof" triangles="@../grid.triangles" colorBy="displacement"
                   scalarScale="1000"/>
  </Node>
  <Node name="control">
    <!-- node 162: the centre of the top face; node 89: the +x side at mid-height -->
    <ForcePointActuator name="press" index="162" direction="0 0 -1" maxForce="3"/>
    <PositionEffector name="bulge" indices="89" target="0.0208 0 0.03" weight="1 0 0"/>
    <QPInverseSolver name="qp" model="@/object/fem" epsilon="1e-9"/>
    <!-- the target, red -->
    <VisualMarkers positions="@bulge.target" radius="0.0012" color="0.85 0.2 0.2"/>
    <FieldMonitor fields="press.force bulge.position bulge.errorNorm qp.status qp.residual qp.contactRounds qp.touchingContacts /object/fem.linearizationError
                          /object/support.contactForce /object/support.contacts
                          /object/support.penetration"
                  file="inverse_table.csv"/>
  </Node>
</Node>

<?xml version="1.0"?>
<!-- The paper's task [Ficuciello et al., IROS 2018, Sec. III-IV]: a soft cylinder (radius 3 cm,
     height 8 cm, E = 7489 Pa, nu = 0.05 as estimated in the paper, foam of 100 kg/m^3) stands
     with its base held (in the palm: base nodes fixed, which also removes the rigid-body modes)
     and is deformed by three fingertip forces (thumb, index, middle) acting along the inward
     surface normals, so that three control points on its top rim follow a planned trajectory
     (a lateral bend: +6 mm in x, +4 mm in y, then -4 / -3 mm, back to rest; z not controlled).

     Two loops, as in the paper: the FEM loop at 50 Hz (forward static solve under the newest
     forces, tangent factorisation, compliance W and free motion) and the QP loop at 600 Hz
     (forces within 0 .. 1.5 N, at most 0.05 N change per QP step, finger stroke -5 .. 20 mm),
     deterministic here (threaded="false"; with "true" the QP loop runs in its own thread, which
     is why the actuators, effectors, trajectory and monitor sit in the control node). Run 4 s:
       pliant run scenes/paper/inverse_cylinder.xml --until 4
     It writes inverse_cylinder.csv (time, targets, effector positions, lambda, delta, QP
     residual, linearisation error, every FEM tick) and inverse_cylinder_snapshots/ (a picture
     each second: displacement in mm, targets red, effectors blue).

     Grid nodes (i, j, k), index i + 7 (j + 7 k), k = 0 at the base, 8 at the top (2592
     tetrahedra, 441 nodes): thumb (6, 3, 5) = 272 at (3, 0, 5) cm, index (0, 1, 6) = 301 at
     (-2.4, -1.8, 6) cm, middle (0, 5, 4) = 231 at (-2.4, 1.8, 4) cm; effectors (6, 6, 8) = 440,
     (0, 3, 8) = 413, (3, 0, 8) = 395 on the top rim. -->
<Node name="root" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="inverse"/>
  <RequiredPlugin name="render"/>
  <MultiRateAnimationLoop subloops="object control" rates="50 600" threaded="false"/>
  <CylinderGridTopology name="grid" n="7 7 9" radius="0.03" length="0.08"/>
  <Camera name="front" width="480" height="360" position="0.16 -0.2 0.17" lookAt="0 0 0.04"/>
  <VisualPlane point="0 0 0" normal="0 0 1" halfSize="0.08" cellSize="0.01"/>
  <Snapshot camera="@front" every="600" directory="inverse_cylinder_snapshots"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="7489" poissonRatio="0.05"
                              method="svd"/>
    <DiagonalMass name="mass" massDensity="100"/>
    <BoxROI name="base" position="@../grid.position" box="-0.1 -0.1 -0.001 0.1 0.1 0.001"/>
    <FixedConstraint name="palm" indices="@base.indices"/>
    <InverseFemSolver name="fem" topology="@../grid" state="@dof" forceField="@elastic"
                      mass="@mass" constraints="@palm" actuators="@/control/thumb @/control/index @/control/middle"
                      effectors="@/control/rim"/>
    <VisualSurface state="@dof" triangles="@../grid.triangles" colorBy="displacement"
                   scalarScale="1000" legendTitle="|u| (mm)"/>
  </Node>
  <Node name="control">
    <TargetTrajectory name="trajectory" points="3"
                      times="0 0.5 1.25 2 2.75 3.5 4"
                      waypoints="0.0212132 0.0212132 0.08  -0.03 0 0.08  0 -0.03 0.08
                        0.0212132 0.0212132 0.08  -0.03 0 0.08  0 -0.03 0.08
                        0.0272132 0.0212132 0.08  -0.024 0 0.08  0.006 -0.03 0.08
                        0.0212132 0.0252132 0.08  -0.03 0.004 0.08  0 -0.026 0.08
                        0.0172132 0.0182132 0.08  -0.034 -0.003 0.08  -0.004 -0.033 0.08
                        0.0212132 0.0212132 0.08  -0.03 0 0.08  0 -0.03 0.08
                        0.0212132 0.0212132 0.08  -0.03 0 0.08  0 -0.03 0.08"/>
    <ForcePointActuator name="thumb" index="272" minForce="0" maxForce="1.5"
                        minDisplacement="-0.005" maxDisplacement="0.02" maxForceVariation="0.05"/>
    <ForcePointActuator name="index" index="301" minForce="0" maxForce="1.5"
                        minDisplacement="-0.005" maxDisplacement="0.02" maxForceVariation="0.05"/>
    <ForcePointActuator name="middle" index="231" minForce="0" maxForce="1.5"
                        minDisplacement="-0.005" maxDisplacement="0.02" maxForceVariation="0.05"/>
    <PositionEffector name="rim" indices="440 413 395" weight="1 1 0"
                      target="@trajectory.position"/>
    <QPInverseSolver name="qp" model="@/object/fem" epsilon="1e-4"/>
    <VisualPoints points="@trajectory.position" color="0.9 0.1 0.1" pointSize="6"/>
    <VisualPoints points="@rim.position" color="0.1 0.3 0.9" pointSize="6"/>
    <FieldMonitor fields="trajectory.position rim.position qp.lambda qp.delta qp.residual qp.linearizationError"
                  file="inverse_cylinder.csv" every="12"/>
  </Node>
</Node>

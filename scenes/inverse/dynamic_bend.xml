<?xml version="1.0"?>
<!-- The inverse problem on the dynamic FEM: InverseFemSolver dynamics="implicitEuler" makes
     every FEM update one implicit-Euler step (EulerImplicitSolver's scheme, h = 1/50 s, the
     FEM loop's dt; Rayleigh damping a_k = 0.05 s, a_m = 0.5 1/s) under the forces the QP chose
     on W = h^2 H A^-1 H^T, so the fingertips control where the object is at the end of each
     step, inertia included (the quasi-static paper scene is scenes/paper/inverse_cylinder.xml).

     A soft cylinder (r 2 cm, h 6 cm, E = 7489 Pa, nu = 0.3, 100 kg/m^3; 5 x 5 x 7 nodes, index
     i + 5 (j + 5 k)) held at its base; three fingertips push along the inward normals (0 .. 0.5
     N): (4, 2, 4) = 114 at +x, (0, 1, 5) = 130 and (0, 3, 3) = 90 on the -x side; the top
     centre (2, 2, 6) = 162 follows +3 mm in x, then +2 mm in y, then back (z free). Run:
       pliant run scenes/inverse/dynamic_bend.xml --until 2
     It writes dynamic_bend.csv (time, target, top position, lambda, delta, QP residual, every
     FEM step). -->
<Node name="root" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="inverse"/>
  <MultiRateAnimationLoop subloops="object control" rates="50 600"/>
  <CylinderGridTopology name="grid" n="5 5 7" radius="0.02" length="0.06"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="7489" poissonRatio="0.3" method="svd"/>
    <DiagonalMass name="mass" massDensity="100"/>
    <BoxROI name="base" position="@../grid.position" box="-1 -1 -0.001 1 1 0.001"/>
    <FixedConstraint name="palm" indices="@base.indices"/>
    <InverseFemSolver name="fem" topology="@../grid" state="@dof" forceField="@elastic"
                      mass="@mass" constraints="@palm" dynamics="implicitEuler"
                      rayleighStiffness="0.05" rayleighMass="0.5"
                      actuators="@/control/a0 @/control/a1 @/control/a2" effectors="@/control/top"/>
  </Node>
  <Node name="control">
    <TargetTrajectory name="trajectory" points="1" times="0 0.25 0.75 1.1 1.5 2"
                      waypoints="0 0 0.06  0 0 0.06  0.003 0 0.06  0.003 0.002 0.06
                                 0 0 0.06  0 0 0.06"/>
    <ForcePointActuator name="a0" index="114" maxForce="0.5"/>
    <ForcePointActuator name="a1" index="130" maxForce="0.5"/>
    <ForcePointActuator name="a2" index="90" maxForce="0.5"/>
    <PositionEffector name="top" indices="162" weight="1 1 0" target="@trajectory.position"/>
    <QPInverseSolver name="qp" model="@/object/fem" epsilon="1e-6"/>
    <FieldMonitor fields="trajectory.position top.position qp.lambda qp.delta qp.residual"
                  file="dynamic_bend.csv" every="12"/>
  </Node>
</Node>

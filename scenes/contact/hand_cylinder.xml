<?xml version="1.0"?>
<!-- The whole S5FH closing by its nine motors on a soft cylinder (R 18 mm, 10 cm long across the
     four fingers, E 30 kPa, nu 0.35, 50 g) held at both ends: all 23 link meshes
     (hand/data/s5fh/meshes) posed by SchunkHand collide with the cylinder's boundary through
     FCL; the contacts are frictionless Lagrange multipliers in implicit Euler (the LCP solved
     exactly by principal pivoting), up to about 120 at once. Each link reports the object's
     reaction on it (its force output); hand_cylinder.csv gets the totals per step. -->
<Node name="root" dt="0.025" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="hand"/>
  <RequiredPlugin name="contact"/>
  <RequiredPlugin name="render"/>
  <SchunkHand name="svh"/>
  <!-- every motor from the open hand (0) over 1 s: fingers 0.6 rad, thumb opposition 0.9, spread 0.2 -->
  <MotorTrajectory name="close" hand="@svh" times="0 1"
                   positions="0 0 0 0 0 0 0 0 0   0.6 0.9 0.6 0.6 0.6 0.6 0.6 0.6 0.2"/>
  <Camera name="front" width="480" height="360" fovY="40" position="0.13 0.21 0.21"
          lookAt="0.005 0.03 0.14" background="0.93 0.95 0.98"/>
  <!-- the hand as drawn by scenes/hand/hand_visual.xml -->
  <VisualMesh name="m1" filename="../../hand/data/s5fh/meshes/base10.stl" link="1" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m5" filename="../../hand/data/s5fh/meshes/h10.stl" link="5" translation="0 0.01313 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m6" filename="../../hand/data/s5fh/meshes/h11.stl" link="6" translation="-0.0007 0 -0.01002" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m11" filename="../../hand/data/s5fh/meshes/d10.stl" link="11" translation="0 0 0.02442" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m13" filename="../../hand/data/s5fh/meshes/d11.stl" link="13" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m14" filename="../../hand/data/s5fh/meshes/d12.stl" link="14" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m15" filename="../../hand/data/s5fh/meshes/d13.stl" link="15" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m16" filename="../../hand/data/s5fh/meshes/f10.stl" link="16" translation="0 0 0.01321" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m17" filename="../../hand/data/s5fh/meshes/f11.stl" link="17" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m18" filename="../../hand/data/s5fh/meshes/f12.stl" link="18" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m19" filename="../../hand/data/s5fh/meshes/f13.stl" link="19" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m20" filename="../../hand/data/s5fh/meshes/f20.stl" link="20" translation="0 0 0.01321" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m21" filename="../../hand/data/s5fh/meshes/f21.stl" link="21" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m22" filename="../../hand/data/s5fh/meshes/f22.stl" link="22" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m23" filename="../../hand/data/s5fh/meshes/f23.stl" link="23" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m24" filename="../../hand/data/s5fh/meshes/f30.stl" link="24" translation="0 0 -0.01321" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m25" filename="../../hand/data/s5fh/meshes/f31.stl" link="25" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m26" filename="../../hand/data/s5fh/meshes/f32.stl" link="26" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m27" filename="../../hand/data/s5fh/meshes/f33.stl" link="27" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m28" filename="../../hand/data/s5fh/meshes/f40.stl" link="28" translation="0 0 -0.01321" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m29" filename="../../hand/data/s5fh/meshes/f41.stl" link="29" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m30" filename="../../hand/data/s5fh/meshes/f42.stl" link="30" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <VisualMesh name="m31" filename="../../hand/data/s5fh/meshes/f43.stl" link="31" translation="0 0 0" rotation="0 0 0" linkPositions="@svh.linkPositions" linkRotations="@svh.linkRotations"/>
  <!-- axis along x over the index finger (x from -0.045 to -0.005), centre y 0.05, z 0.165 -->
    <CylinderMesh name="mesh" radius="0.018" height="0.1" elementSize="0.005"
                rotation="0 1.5707963267948966 0" translation="-0.045 0.042 0.15"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="30000" poissonRatio="0.35" method="polar"/>
    <UniformMass name="mass" totalMass="0.05"/>
    <BoxROI name="end0" position="@../mesh.position" box="-0.0451 -1 -1 -0.0449 1 1"/>
    <BoxROI name="end1" position="@../mesh.position" box="0.0549 -1 -1 0.0551 1 1"/>
    <FixedConstraint name="fixed0" indices="@end0.indices"/>
    <FixedConstraint name="fixed1" indices="@end1.indices"/>
    <RigidMeshModel name="c1" filename="../../hand/data/s5fh/meshes/base10.stl" link="1" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c5" filename="../../hand/data/s5fh/meshes/h10.stl" link="5" translation="0 0.01313 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c6" filename="../../hand/data/s5fh/meshes/h11.stl" link="6" translation="-0.0007 0 -0.01002"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c11" filename="../../hand/data/s5fh/meshes/d10.stl" link="11" translation="0 0 0.02442"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c13" filename="../../hand/data/s5fh/meshes/d11.stl" link="13" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c14" filename="../../hand/data/s5fh/meshes/d12.stl" link="14" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c15" filename="../../hand/data/s5fh/meshes/d13.stl" link="15" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c16" filename="../../hand/data/s5fh/meshes/f10.stl" link="16" translation="0 0 0.01321"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c17" filename="../../hand/data/s5fh/meshes/f11.stl" link="17" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c18" filename="../../hand/data/s5fh/meshes/f12.stl" link="18" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c19" filename="../../hand/data/s5fh/meshes/f13.stl" link="19" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c20" filename="../../hand/data/s5fh/meshes/f20.stl" link="20" translation="0 0 0.01321"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c21" filename="../../hand/data/s5fh/meshes/f21.stl" link="21" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c22" filename="../../hand/data/s5fh/meshes/f22.stl" link="22" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c23" filename="../../hand/data/s5fh/meshes/f23.stl" link="23" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c24" filename="../../hand/data/s5fh/meshes/f30.stl" link="24" translation="0 0 -0.01321"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c25" filename="../../hand/data/s5fh/meshes/f31.stl" link="25" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c26" filename="../../hand/data/s5fh/meshes/f32.stl" link="26" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c27" filename="../../hand/data/s5fh/meshes/f33.stl" link="27" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c28" filename="../../hand/data/s5fh/meshes/f40.stl" link="28" translation="0 0 -0.01321"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c29" filename="../../hand/data/s5fh/meshes/f41.stl" link="29" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c30" filename="../../hand/data/s5fh/meshes/f42.stl" link="30" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <RigidMeshModel name="c31" filename="../../hand/data/s5fh/meshes/f43.stl" link="31" translation="0 0 0"
                    rotation="0 0 0" group="0" linkPositions="@../svh.linkPositions"
                    linkRotations="@../svh.linkRotations"/>
    <LagrangianContactResponse name="contact" topology="@../mesh"
                               models="@c1 @c5 @c6 @c11 @c13 @c14 @c15 @c16 @c17 @c18 @c19 @c20
                                       @c21 @c22 @c23 @c24 @c25 @c26 @c27 @c28 @c29 @c30 @c31"/>
    <ContactEulerSolver name="euler" topology="@../mesh" state="@dof" forceField="@fem" mass="@mass"
                        constraints="@fixed0 @fixed1" responses="@contact" rayleighMass="1"
                        rayleighStiffness="0.05"/>
    <VisualSurface state="@dof" triangles="@../mesh.triangles" colorBy="displacement"
                   scalarScale="1000"/>
    <FieldMonitor fields="contact.contactForce contact.contacts contact.penetration euler.iterations euler.status"
                  file="hand_cylinder.csv"/>
  </Node>
</Node>

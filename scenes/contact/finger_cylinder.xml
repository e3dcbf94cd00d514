<?xml version="1.0"?>
<!-- The S5FH's index finger closing by its motors on a soft cylinder (R 15 mm, 40 mm long,
     E 30 kPa, nu 0.35, 20 g) held at both ends under its weight: the proximal, middle and
     distal links' CAD meshes (hand/data/s5fh/meshes) posed by SchunkHand, FCL detection
     against the cylinder's boundary, Lagrange multipliers with Coulomb friction (mu 0.5) in
     implicit Euler. Each link
     reports the object's reaction on it (l.force, p.force, t.force: the finger's contact
     forces); finger_cylinder.csv gets them per step. -->
<Node name="root" dt="0.025" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="hand"/>
  <RequiredPlugin name="contact"/>
  <RequiredPlugin name="render"/>
  <SchunkHand name="svh"/>
  <!-- index distal and proximal motors (channels 2 and 3) from 0.3 to 0.5 rad in 0.5 s -->
  <MotorTrajectory name="close" hand="@svh" times="0 0.5"
                   positions="0 0 0.3 0.3 0 0 0 0 0   0 0 0.5 0.5 0 0 0 0 0"/>
  <Camera name="side" width="480" height="360" fovY="40" position="-0.17 -0.10 0.19"
          lookAt="-0.02 0.03 0.16" background="0.93 0.95 0.98"/>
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
  <CylinderMesh name="mesh" radius="0.015" height="0.04" elementSize="0.004"
                rotation="0 1.5707963267948966 0" translation="-0.045 0.05 0.165"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="30000" poissonRatio="0.35" method="polar"/>
    <UniformMass name="mass" totalMass="0.02"/>
    <BoxROI name="end0" position="@../mesh.position" box="-0.0451 -1 -1 -0.0449 1 1"/>
    <BoxROI name="end1" position="@../mesh.position" box="-0.0051 -1 -1 -0.0049 1 1"/>
    <FixedConstraint name="fixed0" indices="@end0.indices"/>
    <FixedConstraint name="fixed1" indices="@end1.indices"/>
    <RigidMeshModel name="l" filename="../../hand/data/s5fh/meshes/f11.stl" group="0"
                    linkPositions="@../svh.linkPositions" linkRotations="@../svh.linkRotations"
                    link="17"/>
    <RigidMeshModel name="p" filename="../../hand/data/s5fh/meshes/f12.stl" group="0"
                    linkPositions="@../svh.linkPositions" linkRotations="@../svh.linkRotations"
                    link="18"/>
    <RigidMeshModel name="t" filename="../../hand/data/s5fh/meshes/f13.stl" group="0"
                    linkPositions="@../svh.linkPositions" linkRotations="@../svh.linkRotations"
                    link="19"/>
    <LagrangianContactResponse name="contact" topology="@../mesh" models="@l @p @t"
                               friction="0.5"/>
    <ContactEulerSolver name="euler" topology="@../mesh" state="@dof" forceField="@fem" mass="@mass"
                  constraints="@fixed0 @fixed1" responses="@contact" rayleighMass="1"
                        rayleighStiffness="0.05"/>
    <VisualSurface state="@dof" triangles="@../mesh.triangles" colorBy="displacement"
                   scalarScale="1000"/>
    <FieldMonitor fields="contact.contactForce contact.contacts contact.penetration l.force p.force t.force euler.activeContacts euler.slidingContacts euler.status"
                  file="finger_cylinder.csv"/>
  </Node>
</Node>

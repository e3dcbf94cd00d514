<?xml version="1.0"?>
<!-- The right S5FH drawn by the renderer: one VisualMesh per <visual> of hand/data/s5fh/s5fh.urdf,
     each following its link's pose from SchunkHand (link = index in SchunkHand's linkPositions,
     translation / rotation = the visual's origin in its link). Draw a pose with
     `pliant run scenes/hand/hand_visual.xml`, giving one step, a snapshot file and
     svh.motorPositions (9 motor angles, rad) through the set option (see docs/hand.md). -->
<Node name="root" dt="0.01">
  <RequiredPlugin name="hand"/>
  <RequiredPlugin name="render"/>
  <SchunkHand name="svh" motorPositions="0.6 0.4 0.5 0.3 0.6 0.4 0.5 0.5 0.2"/>
  <Camera name="front" width="480" height="360" fovY="40" position="0.30 0.24 0.28" lookAt="0.0 0.0 0.12" background="0.93 0.95 0.98"/>
  <VisualPlane point="0 0 0" halfSize="0.3" cellSize="0.05"/>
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
</Node>

<?xml version="1.0"?>
<!-- A calibration template for recordings made by `pliant synth`: its generator presses with a
     point load at the reported vertex (no footprint) and holds the base with a penalty of
     1e4 N/m per node. Use: pliant calibrate REC - -scene scenes/calibration/synth_press.xml
     (the same as the built-in template with - -set object/spread.radius=0
     - -set object/table.stiffness=10000).

     The calibration press (Ficuciello et al., Sec. II-A): the object on a frictionless table,
     pressed by the measured load(s) at the reported vertex, in quasi-static equilibrium.
     `pliant calibrate` loads one copy of this scene per loaded frame and sets, before Init:
       object/loader.filename        the recording's mesh
       object/spread.nodes, .loads   the frame's loads (node indices, forces in N)
       object/table.normal, .offset  the recording's support plane
       object/anchor.indices, .fixedDirections and object/spin.* : the in-plane rigid modes of
                                     the frictionless table (two bottom nodes, 3 dofs: no
                                     reaction for loads normal to the table)
       gravity                       the recording's gravity (used only if useGravity is true)
     Any numeric field here can be fitted: pliant calibrate REC - -fit object/fem.youngModulus ...
     The components named above must keep their names. -->
<Node name="root" dt="1" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="calibration"/>
  <Node name="object">
    <MeshGmshLoader name="loader"/>
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="10000" poissonRatio="0.3" method="polar"/>
    <DiagonalMass name="mass" massDensity="1000"/>
    <!-- The reported load as a point load at the vertex (radius 0), as the generator applies
         it; a real indenter's footprint is a disc radius in m, and can be fitted too. -->
    <DiscLoad name="spread" position="@loader.position" triangles="@loader.triangles"
              radius="0"/>
    <ConstantForceField name="load" indices="@spread.indices" forces="@spread.forces"/>
    <PartialFixedConstraint name="anchor" fixedDirections="1 1 0"/>
    <PartialFixedConstraint name="spin" fixedDirections="0 1 0"/>
    <PlaneContact name="table" normal="0 0 1" offset="0" stiffness="10000"/>
    <CalibrationSolver name="solver" topology="@loader" state="@dof" forceField="@fem"
                       mass="@mass" partialConstraints="@anchor @spin" forces="@load"
                       contact="@table" useGravity="false" forceTolerance="1e-7"
                       displacementTolerance="1e-7"/>
  </Node>
</Node>

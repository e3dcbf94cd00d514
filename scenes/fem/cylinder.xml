<?xml version="1.0"?>
<!-- SOFA's cylinder.scn: CylinderGrid 9x9x27 (r 5, length 40, 9984 tetrahedra), fixed at
     z = 0, bending under gravity -y; implicit Euler with a direct solve (here CG
     preconditioned by the last CHOLMOD factor, refactorised when CG needs 8 iterations).
     After 200 steps the node at rest (0, 5, 40) ends at SOFA's (0.00214829, -17.0596473,
     38.3285298). -->
<Node name="root" dt="0.01" gravity="0 -9 0">
  <RequiredPlugin name="fem"/>
  <CylinderGridTopology name="grid" n="9 9 27" center="0 0 0" axis="0 0 1" radius="5"
                        length="40"/>
  <Node name="cylinder">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="1000" poissonRatio="0.4"
                              method="large"/>
    <DiagonalMass name="mass" massDensity="0.2"/>
    <BoxROI name="box" position="@../grid.position" box="-6 -6 -1 6 6 0.1"/>
    <FixedConstraint name="fixed" indices="@box.indices"/>
    <EulerImplicitSolver name="solver" topology="@../grid" state="@dof" forceField="@elastic"
                         mass="@mass" constraints="@fixed" rayleighStiffness="0.1"
                         rayleighMass="0.1" linearSolver="factor_pcg" refactorIterations="8"/>
  </Node>
</Node>

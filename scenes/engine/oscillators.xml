<?xml version="1.0"?>
<!-- The engine demo: physics at 100 Hz, a monitor at 1 kHz reading the physics' latest
     results, an included sub-scene, and a plugin loaded by name. -->
<Node name="root" gravity="0 0 -9.81">
  <RequiredPlugin name="example"/>
  <MultiRateAnimationLoop subloops="physics monitor" rates="100 1000"/>
  <Node name="physics">
    <HarmonicOscillator name="springs" restPositions="0 0 0  0.1 0 0  0.2 0 0"
                        positions="0 0 0.05  0.1 0 0.02  0.2 0 -0.03"
                        mass="0.2" stiffness="40" damping="0.3" useGravity="true"/>
    <include href="pendulum_bob.xml" name="bob"/>
  </Node>
  <Node name="monitor">
    <FieldMonitor fields="../physics/springs.energy ../physics/bob/spring.positions"
                  file="oscillators_monitor.csv" every="10"/>
  </Node>
</Node>

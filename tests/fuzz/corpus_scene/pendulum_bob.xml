<?xml version="1.0"?>
<!-- A sub-scene included by oscillators.xml: one stiff, lightly damped point. -->
<Node name="bob">
  <HarmonicOscillator name="spring" restPositions="0 0.2 0" positions="0.01 0.2 0"
                      mass="0.05" stiffness="200" damping="0.01"/>
</Node>

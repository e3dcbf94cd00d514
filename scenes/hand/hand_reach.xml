<?xml version="1.0"?>
<!-- The S5FH reaching three fingertip targets with thumb, index and middle, by the
     paper's transpose CLIK at 1 kHz inside 100 Hz scene steps. The per-step errors go to
     hand_reach_errors.csv. The targets are the tips at motors
     (0.6 0.9 0.5 0.45 0.5 0.45 0 0 0.2) rad, rounded to 0.1 mm; ring and pinky hold. -->
<Node name="root" dt="0.01">
  <RequiredPlugin name="hand"/>
  <SchunkHand name="svh" side="right"/>
  <FingertipTargets name="targets" fingers="thumb index middle"
                    positions="-0.0080 0.0366 0.1311  -0.0310 0.0513 0.1703  0.0000 0.0570 0.1759"/>
  <CLIKController name="clik" hand="@svh" targets="@targets" method="transpose" rate="1000"
                  gain="20000"/>
  <FieldMonitor fields="clik.fingerErrors clik.centroidError clik.maxError"
                file="hand_reach_errors.csv" every="1"/>
</Node>

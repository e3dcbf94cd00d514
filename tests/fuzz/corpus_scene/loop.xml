<Node name="root" dt="0.01" gravity="0 0 -9.81">
  <MultiRateAnimationLoop subloops="a b" rates="50 100"/>
  <Node name="a"><include href="a.xml" name="inc"/></Node>
  <Node name="b"><FieldMonitor fields="../a.dt" file="/dev/null" every="2"/></Node>
  <DefaultAnimationLoop/>
</Node>

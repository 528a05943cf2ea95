<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP4 roadworks. Two 3.5 m lanes centred on y = 0 (spreadType center): lane 0 (right) spans
     y = -3.5..0, lane 1 (left) y = 0..3.5. On "works" (x = 200..360 m) lane 0 is closed to all
     traffic, so SUMO traffic merges left on "approach"; the bollards are in objects.add.xml. -->
<edges>
    <edge id="approach" from="A" to="B" numLanes="2" speed="13.89" priority="2" width="3.50" spreadType="center"/>
    <edge id="works" from="B" to="C" numLanes="2" speed="13.89" priority="2" width="3.50" spreadType="center">
        <lane index="0" disallow="all"/>
    </edge>
    <edge id="exit" from="C" to="D" numLanes="2" speed="13.89" priority="2" width="3.50" spreadType="center"/>
</edges>

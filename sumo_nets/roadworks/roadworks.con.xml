<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP4: lane-to-lane connections, given explicitly so that netconvert adds no lateral jump
     from works lane 1 onto exit lane 0. The closed works lane 0 has no connections at all. -->
<connections>
    <connection from="approach" to="works" fromLane="1" toLane="1"/>
    <connection from="works" to="exit" fromLane="1" toLane="1"/>
</connections>

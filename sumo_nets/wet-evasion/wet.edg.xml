<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP8 wet rural road. One 3.5 m lane per direction with a 2 m footpath on both sides
     (lane 0 of every edge is the footpath), wet asphalt: friction 0.5 on every lane. -->
<edges>
    <edge id="WM" from="W" to="M" numLanes="1" speed="13.89" priority="2" width="3.50" sidewalkWidth="2.00" friction="0.5"/>
    <edge id="ME" from="M" to="E" numLanes="1" speed="13.89" priority="2" width="3.50" sidewalkWidth="2.00" friction="0.5"/>
    <edge id="EM" from="E" to="M" numLanes="1" speed="13.89" priority="2" width="3.50" sidewalkWidth="2.00" friction="0.5"/>
    <edge id="MW" from="M" to="W" numLanes="1" speed="13.89" priority="2" width="3.50" sidewalkWidth="2.00" friction="0.5"/>
</edges>

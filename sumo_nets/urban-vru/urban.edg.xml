<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP1 urban street. One 3.2 m lane per direction plus a 2 m sidewalk (lane 0 of every edge;
     vehicles and bicycles drive on lane 1). The main street has priority over the side street. -->
<edges>
    <edge id="main_WC" from="W" to="C" numLanes="1" speed="13.89" priority="3" width="3.20" sidewalkWidth="2.00"/>
    <edge id="main_CW" from="C" to="W" numLanes="1" speed="13.89" priority="3" width="3.20" sidewalkWidth="2.00"/>
    <edge id="main_CE" from="C" to="E" numLanes="1" speed="13.89" priority="3" width="3.20" sidewalkWidth="2.00"/>
    <edge id="main_EC" from="E" to="C" numLanes="1" speed="13.89" priority="3" width="3.20" sidewalkWidth="2.00"/>
    <edge id="side_SC" from="S" to="C" numLanes="1" speed="13.89" priority="1" width="3.20" sidewalkWidth="2.00"/>
    <edge id="side_CS" from="C" to="S" numLanes="1" speed="13.89" priority="1" width="3.20" sidewalkWidth="2.00"/>
    <edge id="side_NC" from="N" to="C" numLanes="1" speed="13.89" priority="1" width="3.20" sidewalkWidth="2.00"/>
    <edge id="side_CN" from="C" to="N" numLanes="1" speed="13.89" priority="1" width="3.20" sidewalkWidth="2.00"/>
</edges>

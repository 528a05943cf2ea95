<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T00:30:36.553102+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roadworks.nod.xml"/>
        <edge-files value="roadworks.edg.xml"/>
        <connection-files value="roadworks.con.xml"/>
    </input>

    <output>
        <output-file value="roadworks.net.xml"/>
        <output.street-names value="false"/>
        <output.original-names value="false"/>
    </output>

    <processing>
        <geometry.remove value="false"/>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
        <junctions.corner-detail value="5"/>
        <junctions.internal-link-detail value="5"/>
    </junctions>

    <report>
        <verbose value="false"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" junctionLinkDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,600.00,0.00" origBoundary="0.00,0.00,600.00,0.00" projParameter="!"/>

    <edge id=":B_0" function="internal">
        <lane id=":B_0_0" index="0" speed="13.89" length="0.10" width="3.50" shape="200.00,1.75 200.00,1.75"/>
    </edge>
    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="13.89" length="0.10" width="3.50" shape="360.00,1.75 360.00,1.75"/>
    </edge>

    <edge id="approach" from="A" to="B" priority="2" spreadType="center">
        <lane id="approach_0" index="0" speed="13.89" length="200.00" width="3.50" shape="0.00,-1.75 200.00,-1.75"/>
        <lane id="approach_1" index="1" speed="13.89" length="200.00" width="3.50" shape="0.00,1.75 200.00,1.75"/>
    </edge>
    <edge id="exit" from="C" to="D" priority="2" spreadType="center">
        <lane id="exit_0" index="0" speed="13.89" length="240.00" width="3.50" shape="360.00,-1.75 600.00,-1.75"/>
        <lane id="exit_1" index="1" speed="13.89" length="240.00" width="3.50" shape="360.00,1.75 600.00,1.75"/>
    </edge>
    <edge id="works" from="B" to="C" priority="2" spreadType="center">
        <lane id="works_0" index="0" disallow="all" speed="13.89" length="160.00" width="3.50" shape="200.00,-1.75 360.00,-1.75"/>
        <lane id="works_1" index="1" speed="13.89" length="160.00" width="3.50" shape="200.00,1.75 360.00,1.75"/>
    </edge>

    <junction id="A" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,3.50 0.00,-3.50"/>
    <junction id="B" type="priority" x="200.00" y="0.00" incLanes="approach_0 approach_1" intLanes=":B_0_0" shape="200.00,3.50 200.00,-3.50 200.00,3.50">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="C" type="priority" x="360.00" y="0.00" incLanes="works_0 works_1" intLanes=":C_0_0" shape="360.00,3.50 360.00,0.00 360.00,3.50">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="D" type="dead_end" x="600.00" y="0.00" incLanes="exit_0 exit_1" intLanes="" shape="600.00,-3.50 600.00,3.50"/>

    <connection from="approach" to="works" fromLane="1" toLane="1" via=":B_0_0" dir="s" state="M"/>
    <connection from="works" to="exit" fromLane="1" toLane="1" via=":C_0_0" dir="s" state="M"/>

    <connection from=":B_0" to="works" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_0" to="exit" fromLane="0" toLane="1" dir="s" state="M"/>

</net>

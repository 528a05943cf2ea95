<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T00:30:36.928775+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="wet.nod.xml"/>
        <edge-files value="wet.edg.xml"/>
        <connection-files value="wet.con.xml"/>
    </input>

    <output>
        <output-file value="wet.net.xml"/>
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

    <pedestrian>
        <crossings.guess value="false"/>
        <walkingareas value="true"/>
    </pedestrian>

    <report>
        <verbose value="false"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" junctionLinkDetail="5" walkingareas="true" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,500.00,0.00" origBoundary="0.00,0.00,500.00,0.00" projParameter="!"/>

    <edge id=":E_w0" function="walkingarea">
        <lane id=":E_w0_0" index="0" allow="pedestrian" speed="2.78" length="9.00" width="2.00" shape="500.00,3.50 500.00,5.50 500.00,-5.50 500.00,-3.50"/>
    </edge>
    <edge id=":M_0" function="internal">
        <lane id=":M_0_0" index="0" disallow="pedestrian" speed="13.89" friction="0.50" length="3.00" width="3.50" shape="251.50,1.75 248.50,1.75"/>
    </edge>
    <edge id=":M_1" function="internal">
        <lane id=":M_1_0" index="0" disallow="pedestrian" speed="13.89" friction="0.50" length="3.00" width="3.50" shape="248.50,-1.75 251.50,-1.75"/>
    </edge>
    <edge id=":M_c0" function="crossing" crossingEdges="MW WM">
        <lane id=":M_c0_0" index="0" allow="pedestrian" speed="2.78" length="7.00" width="3.00" shape="250.00,3.50 250.00,-3.50" outlineShape="248.50,3.50 248.50,-3.50 251.50,-4.25 251.50,-5.50 248.50,-5.50 248.50,-3.50 251.50,-3.50 251.50,3.50"/>
    </edge>
    <edge id=":M_w0" function="walkingarea">
        <lane id=":M_w0_0" index="0" allow="pedestrian" speed="2.78" length="2.20" width="3.00" shape="251.50,3.50 248.50,3.50 248.50,5.50 251.50,5.50 251.50,3.50"/>
    </edge>
    <edge id=":M_w1" function="walkingarea">
        <lane id=":M_w1_0" index="0" allow="pedestrian" speed="2.78" length="2.20" width="3.00" shape="251.50,-3.50 251.50,-5.50 248.50,-5.50 248.50,-3.50 251.50,-3.50"/>
    </edge>
    <edge id=":W_w0" function="walkingarea">
        <lane id=":W_w0_0" index="0" allow="pedestrian" speed="2.78" length="9.00" width="2.00" shape="0.00,-3.50 0.00,-5.50 0.00,5.50 0.00,3.50"/>
    </edge>

    <edge id="EM" from="E" to="M" priority="2">
        <lane id="EM_0" index="0" allow="pedestrian" speed="13.89" friction="0.50" length="248.50" width="2.00" shape="500.00,4.50 251.50,4.50"/>
        <lane id="EM_1" index="1" disallow="pedestrian" speed="13.89" friction="0.50" length="248.50" width="3.50" shape="500.00,1.75 251.50,1.75"/>
    </edge>
    <edge id="ME" from="M" to="E" priority="2">
        <lane id="ME_0" index="0" allow="pedestrian" speed="13.89" friction="0.50" length="248.50" width="2.00" shape="251.50,-4.50 500.00,-4.50"/>
        <lane id="ME_1" index="1" disallow="pedestrian" speed="13.89" friction="0.50" length="248.50" width="3.50" shape="251.50,-1.75 500.00,-1.75"/>
    </edge>
    <edge id="MW" from="M" to="W" priority="2">
        <lane id="MW_0" index="0" allow="pedestrian" speed="13.89" friction="0.50" length="248.50" width="2.00" shape="248.50,4.50 0.00,4.50"/>
        <lane id="MW_1" index="1" disallow="pedestrian" speed="13.89" friction="0.50" length="248.50" width="3.50" shape="248.50,1.75 0.00,1.75"/>
    </edge>
    <edge id="WM" from="W" to="M" priority="2">
        <lane id="WM_0" index="0" allow="pedestrian" speed="13.89" friction="0.50" length="248.50" width="2.00" shape="0.00,-4.50 248.50,-4.50"/>
        <lane id="WM_1" index="1" disallow="pedestrian" speed="13.89" friction="0.50" length="248.50" width="3.50" shape="0.00,-1.75 248.50,-1.75"/>
    </edge>

    <junction id="E" type="dead_end" x="500.00" y="0.00" incLanes="ME_0 ME_1" intLanes="" shape="500.00,0.00 500.00,-5.50 500.00,0.00"/>
    <junction id="M" type="priority" x="250.00" y="0.00" incLanes="EM_0 EM_1 WM_0 WM_1 :M_w0_0" intLanes=":M_0_0 :M_1_0 :M_c0_0" shape="251.50,5.50 251.50,-5.50 248.50,-5.50 248.50,5.50">
        <request index="0" response="000" foes="100" cont="0"/>
        <request index="1" response="000" foes="100" cont="0"/>
        <request index="2" response="011" foes="011" cont="0"/>
    </junction>
    <junction id="W" type="dead_end" x="0.00" y="0.00" incLanes="MW_0 MW_1" intLanes="" shape="0.00,0.00 0.00,5.50 0.00,0.00"/>

    <connection from="EM" to="MW" fromLane="1" toLane="1" via=":M_0_0" dir="s" state="M"/>
    <connection from="WM" to="ME" fromLane="1" toLane="1" via=":M_1_0" dir="s" state="M"/>

    <connection from=":M_0" to="MW" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":M_1" to="ME" fromLane="0" toLane="1" dir="s" state="M"/>

    <connection from=":E_w0" to="EM" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="ME" to=":E_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_c0" to=":M_w1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_w0" to=":M_c0" fromLane="0" toLane="0" dir="s" state="m"/>
    <connection from=":M_w0" to="MW" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="EM" to=":M_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_w1" to="ME" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="WM" to=":M_w1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":W_w0" to="WM" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="MW" to=":W_w0" fromLane="0" toLane="0" dir="s" state="M"/>
</net>

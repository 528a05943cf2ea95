<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T00:30:36.827415+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="urban.nod.xml"/>
        <edge-files value="urban.edg.xml"/>
        <connection-files value="urban.con.xml"/>
    </input>

    <output>
        <output-file value="urban.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,300.00,200.00" origBoundary="0.00,0.00,300.00,200.00" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" disallow="pedestrian" speed="6.51" length="9.03" width="3.20" shape="148.40,107.20 148.05,104.75 147.00,103.00 145.25,101.95 142.80,101.60"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" disallow="pedestrian" speed="13.89" length="14.40" width="3.20" shape="148.40,107.20 148.40,92.80"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" disallow="pedestrian" speed="8.00" length="14.19" width="3.20" shape="148.40,107.20 148.95,103.35 150.60,100.60 153.35,98.95 157.20,98.40"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" disallow="pedestrian" speed="6.51" length="9.03" width="3.20" shape="157.20,101.60 154.75,101.95 153.00,103.00 151.95,104.75 151.60,107.20"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" disallow="pedestrian" speed="13.89" length="14.40" width="3.20" shape="157.20,101.60 142.80,101.60"/>
    </edge>
    <edge id=":C_5" function="internal">
        <lane id=":C_5_0" index="0" disallow="pedestrian" speed="8.00" length="14.19" width="3.20" shape="157.20,101.60 153.35,101.05 150.60,99.40 148.95,96.65 148.40,92.80"/>
    </edge>
    <edge id=":C_6" function="internal">
        <lane id=":C_6_0" index="0" disallow="pedestrian" speed="6.51" length="9.03" width="3.20" shape="151.60,92.80 151.95,95.25 153.00,97.00 154.75,98.05 157.20,98.40"/>
    </edge>
    <edge id=":C_7" function="internal">
        <lane id=":C_7_0" index="0" disallow="pedestrian" speed="13.89" length="14.40" width="3.20" shape="151.60,92.80 151.60,107.20"/>
    </edge>
    <edge id=":C_8" function="internal">
        <lane id=":C_8_0" index="0" disallow="pedestrian" speed="8.00" length="14.19" width="3.20" shape="151.60,92.80 151.05,96.65 149.40,99.40 146.65,101.05 142.80,101.60"/>
    </edge>
    <edge id=":C_9" function="internal">
        <lane id=":C_9_0" index="0" disallow="pedestrian" speed="6.51" length="9.03" width="3.20" shape="142.80,98.40 145.25,98.05 147.00,97.00 148.05,95.25 148.40,92.80"/>
    </edge>
    <edge id=":C_10" function="internal">
        <lane id=":C_10_0" index="0" disallow="pedestrian" speed="13.89" length="14.40" width="3.20" shape="142.80,98.40 157.20,98.40"/>
    </edge>
    <edge id=":C_11" function="internal">
        <lane id=":C_11_0" index="0" disallow="pedestrian" speed="8.00" length="14.19" width="3.20" shape="142.80,98.40 146.65,98.95 149.40,100.60 151.05,103.35 151.60,107.20"/>
    </edge>
    <edge id=":C_c0" function="crossing" crossingEdges="side_CN side_NC">
        <lane id=":C_c0_0" index="0" allow="pedestrian" speed="2.78" length="6.40" width="4.00" shape="153.20,105.20 146.80,105.20" outlineShape="153.30,107.20 146.70,107.20 142.80,103.20 142.80,105.20 144.80,107.20 146.80,107.20 142.80,103.20 157.20,103.20 155.98,103.31 154.98,103.64 154.20,104.20 153.64,104.98 153.31,105.98"/>
    </edge>
    <edge id=":C_c1" function="crossing" crossingEdges="main_CE main_EC">
        <lane id=":C_c1_0" index="0" allow="pedestrian" speed="2.78" length="6.40" width="4.00" shape="155.20,96.80 155.20,103.20" outlineShape="157.20,96.70 157.20,103.30 155.98,103.31 154.98,103.64 154.20,104.20 153.64,104.98 153.53,105.31 153.20,103.20 153.20,96.80 153.53,94.69 153.64,95.02 154.20,95.80 154.98,96.36 155.98,96.69"/>
    </edge>
    <edge id=":C_c2" function="crossing" crossingEdges="side_CS side_SC">
        <lane id=":C_c2_0" index="0" allow="pedestrian" speed="2.78" length="6.40" width="4.00" shape="146.80,94.80 153.20,94.80" outlineShape="146.70,92.80 153.30,92.80 157.20,96.80 157.20,94.80 155.20,92.80 153.20,92.80 157.20,96.80 142.80,96.80 144.02,96.69 145.02,96.36 145.80,95.80 146.36,95.02 146.69,94.02"/>
    </edge>
    <edge id=":C_c3" function="crossing" crossingEdges="main_CW main_WC">
        <lane id=":C_c3_0" index="0" allow="pedestrian" speed="2.78" length="6.40" width="4.00" shape="144.80,103.20 144.80,96.80" outlineShape="142.80,103.30 142.80,96.70 144.02,96.69 145.02,96.36 145.80,95.80 146.36,95.02 146.47,94.69 146.80,96.80 146.80,103.20 146.47,105.31 146.36,104.98 145.80,104.20 145.02,103.64 144.02,103.31"/>
    </edge>
    <edge id=":C_w0" function="walkingarea">
        <lane id=":C_w0_0" index="0" allow="pedestrian" speed="2.78" length="3.30" width="4.00" shape="142.80,103.20 142.80,105.20 144.80,107.20 146.80,107.20 146.69,105.98 146.36,104.98 145.80,104.20 145.02,103.64 144.02,103.31"/>
    </edge>
    <edge id=":C_w1" function="walkingarea">
        <lane id=":C_w1_0" index="0" allow="pedestrian" speed="2.78" length="3.30" width="4.00" shape="153.20,107.20 155.20,107.20 157.20,105.20 157.20,103.20 155.98,103.31 154.98,103.64 154.20,104.20 153.64,104.98 153.31,105.98"/>
    </edge>
    <edge id=":C_w2" function="walkingarea">
        <lane id=":C_w2_0" index="0" allow="pedestrian" speed="2.78" length="3.30" width="4.00" shape="157.20,96.80 157.20,94.80 155.20,92.80 153.20,92.80 153.31,94.02 153.64,95.02 154.20,95.80 154.98,96.36 155.98,96.69"/>
    </edge>
    <edge id=":C_w3" function="walkingarea">
        <lane id=":C_w3_0" index="0" allow="pedestrian" speed="2.78" length="3.30" width="4.00" shape="146.80,92.80 144.80,92.80 142.80,94.80 142.80,96.80 144.02,96.69 145.02,96.36 145.80,95.80 146.36,95.02 146.69,94.02"/>
    </edge>
    <edge id=":E_w0" function="walkingarea">
        <lane id=":E_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="300.00,103.20 300.00,105.20 300.00,94.80 300.00,96.80"/>
    </edge>
    <edge id=":N_w0" function="walkingarea">
        <lane id=":N_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="146.80,200.00 144.80,200.00 155.20,200.00 153.20,200.00"/>
    </edge>
    <edge id=":S_w0" function="walkingarea">
        <lane id=":S_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="153.20,0.00 155.20,0.00 144.80,0.00 146.80,0.00"/>
    </edge>
    <edge id=":W_w0" function="walkingarea">
        <lane id=":W_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="0.00,96.80 0.00,94.80 0.00,105.20 0.00,103.20"/>
    </edge>

    <edge id="main_CE" from="C" to="E" priority="3">
        <lane id="main_CE_0" index="0" allow="pedestrian" speed="13.89" length="142.80" width="2.00" shape="157.20,95.80 300.00,95.80"/>
        <lane id="main_CE_1" index="1" disallow="pedestrian" speed="13.89" length="142.80" width="3.20" shape="157.20,98.40 300.00,98.40"/>
    </edge>
    <edge id="main_CW" from="C" to="W" priority="3">
        <lane id="main_CW_0" index="0" allow="pedestrian" speed="13.89" length="142.80" width="2.00" shape="142.80,104.20 0.00,104.20"/>
        <lane id="main_CW_1" index="1" disallow="pedestrian" speed="13.89" length="142.80" width="3.20" shape="142.80,101.60 0.00,101.60"/>
    </edge>
    <edge id="main_EC" from="E" to="C" priority="3">
        <lane id="main_EC_0" index="0" allow="pedestrian" speed="13.89" length="142.80" width="2.00" shape="300.00,104.20 157.20,104.20"/>
        <lane id="main_EC_1" index="1" disallow="pedestrian" speed="13.89" length="142.80" width="3.20" shape="300.00,101.60 157.20,101.60"/>
    </edge>
    <edge id="main_WC" from="W" to="C" priority="3">
        <lane id="main_WC_0" index="0" allow="pedestrian" speed="13.89" length="142.80" width="2.00" shape="0.00,95.80 142.80,95.80"/>
        <lane id="main_WC_1" index="1" disallow="pedestrian" speed="13.89" length="142.80" width="3.20" shape="0.00,98.40 142.80,98.40"/>
    </edge>
    <edge id="side_CN" from="C" to="N" priority="1">
        <lane id="side_CN_0" index="0" allow="pedestrian" speed="13.89" length="92.80" width="2.00" shape="154.20,107.20 154.20,200.00"/>
        <lane id="side_CN_1" index="1" disallow="pedestrian" speed="13.89" length="92.80" width="3.20" shape="151.60,107.20 151.60,200.00"/>
    </edge>
    <edge id="side_CS" from="C" to="S" priority="1">
        <lane id="side_CS_0" index="0" allow="pedestrian" speed="13.89" length="92.80" width="2.00" shape="145.80,92.80 145.80,0.00"/>
        <lane id="side_CS_1" index="1" disallow="pedestrian" speed="13.89" length="92.80" width="3.20" shape="148.40,92.80 148.40,0.00"/>
    </edge>
    <edge id="side_NC" from="N" to="C" priority="1">
        <lane id="side_NC_0" index="0" allow="pedestrian" speed="13.89" length="92.80" width="2.00" shape="145.80,200.00 145.80,107.20"/>
        <lane id="side_NC_1" index="1" disallow="pedestrian" speed="13.89" length="92.80" width="3.20" shape="148.40,200.00 148.40,107.20"/>
    </edge>
    <edge id="side_SC" from="S" to="C" priority="1">
        <lane id="side_SC_0" index="0" allow="pedestrian" speed="13.89" length="92.80" width="2.00" shape="154.20,0.00 154.20,92.80"/>
        <lane id="side_SC_1" index="1" disallow="pedestrian" speed="13.89" length="92.80" width="3.20" shape="151.60,0.00 151.60,92.80"/>
    </edge>

    <junction id="C" type="priority" x="150.00" y="100.00" incLanes="side_NC_0 side_NC_1 main_EC_0 main_EC_1 side_SC_0 side_SC_1 main_WC_0 main_WC_1 :C_w1_0 :C_w2_0 :C_w3_0 :C_w0_0" intLanes=":C_0_0 :C_1_0 :C_2_0 :C_3_0 :C_4_0 :C_5_0 :C_6_0 :C_7_0 :C_8_0 :C_9_0 :C_10_0 :C_11_0 :C_c0_0 :C_c1_0 :C_c2_0 :C_c3_0" shape="144.80,107.20 155.20,107.20 155.42,106.09 155.70,105.70 156.09,105.42 156.59,105.26 157.20,105.20 157.20,94.80 156.09,94.58 155.70,94.30 155.42,93.91 155.26,93.41 155.20,92.80 144.80,92.80 144.58,93.91 144.30,94.30 143.91,94.58 143.41,94.74 142.80,94.80 142.80,105.20 143.91,105.42 144.30,105.70 144.58,106.09 144.74,106.59">
        <request index="0"  response="1001000000010000" foes="1001000100010000" cont="0"/>
        <request index="1"  response="0101111000110000" foes="0101111100110000" cont="0"/>
        <request index="2"  response="0011110111110000" foes="0011110111110000" cont="0"/>
        <request index="3"  response="0011000000000000" foes="0011100010000000" cont="0"/>
        <request index="4"  response="1010000000000000" foes="1010100110000111" cont="0"/>
        <request index="5"  response="0110111000000000" foes="0110111110000110" cont="0"/>
        <request index="6"  response="0110010000000000" foes="0110010000000100" cont="0"/>
        <request index="7"  response="0101110000111000" foes="0101110000111100" cont="0"/>
        <request index="8"  response="1100110000110011" foes="1100110000110111" cont="0"/>
        <request index="9"  response="1100000000000000" foes="1100000000100010" cont="0"/>
        <request index="10" response="1010000000000000" foes="1010000111100110" cont="0"/>
        <request index="11" response="1001000000011000" foes="1001000110111110" cont="0"/>
        <request index="12" response="0000000000000000" foes="0000100010001111" cont="0"/>
        <request index="13" response="0000000000000000" foes="0000010001111100" cont="0"/>
        <request index="14" response="0000000000000000" foes="0000001111100010" cont="0"/>
        <request index="15" response="0000000000000000" foes="0000111100010001" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="300.00" y="100.00" incLanes="main_CE_0 main_CE_1" intLanes="" shape="300.00,100.00 300.00,94.80 300.00,100.00"/>
    <junction id="N" type="dead_end" x="150.00" y="200.00" incLanes="side_CN_0 side_CN_1" intLanes="" shape="150.00,200.00 155.20,200.00 150.00,200.00"/>
    <junction id="S" type="dead_end" x="150.00" y="0.00" incLanes="side_CS_0 side_CS_1" intLanes="" shape="150.00,0.00 144.80,0.00 150.00,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="100.00" incLanes="main_CW_0 main_CW_1" intLanes="" shape="0.00,100.00 0.00,105.20 0.00,100.00"/>

    <connection from="main_EC" to="side_CN" fromLane="1" toLane="1" via=":C_3_0" dir="r" state="m"/>
    <connection from="main_EC" to="main_CW" fromLane="1" toLane="1" via=":C_4_0" dir="s" state="m"/>
    <connection from="main_EC" to="side_CS" fromLane="1" toLane="1" via=":C_5_0" dir="l" state="m"/>
    <connection from="main_WC" to="side_CS" fromLane="1" toLane="1" via=":C_9_0" dir="r" state="m"/>
    <connection from="main_WC" to="main_CE" fromLane="1" toLane="1" via=":C_10_0" dir="s" state="m"/>
    <connection from="main_WC" to="side_CN" fromLane="1" toLane="1" via=":C_11_0" dir="l" state="m"/>
    <connection from="side_NC" to="main_CW" fromLane="1" toLane="1" via=":C_0_0" dir="r" state="m"/>
    <connection from="side_NC" to="side_CS" fromLane="1" toLane="1" via=":C_1_0" dir="s" state="m"/>
    <connection from="side_NC" to="main_CE" fromLane="1" toLane="1" via=":C_2_0" dir="l" state="m"/>
    <connection from="side_SC" to="main_CE" fromLane="1" toLane="1" via=":C_6_0" dir="r" state="m"/>
    <connection from="side_SC" to="side_CN" fromLane="1" toLane="1" via=":C_7_0" dir="s" state="m"/>
    <connection from="side_SC" to="main_CW" fromLane="1" toLane="1" via=":C_8_0" dir="l" state="m"/>

    <connection from=":C_0" to="main_CW" fromLane="0" toLane="1" dir="r" state="M"/>
    <connection from=":C_1" to="side_CS" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_2" to="main_CE" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_3" to="side_CN" fromLane="0" toLane="1" dir="r" state="M"/>
    <connection from=":C_4" to="main_CW" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_5" to="side_CS" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_6" to="main_CE" fromLane="0" toLane="1" dir="r" state="M"/>
    <connection from=":C_7" to="side_CN" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_8" to="main_CW" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_9" to="side_CS" fromLane="0" toLane="1" dir="r" state="M"/>
    <connection from=":C_10" to="main_CE" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_11" to="side_CN" fromLane="0" toLane="1" dir="l" state="M"/>

    <connection from=":C_c0" to=":C_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_c1" to=":C_w1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_c2" to=":C_w2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_c3" to=":C_w3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w0" to=":C_c3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w0" to="main_CW" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="side_NC" to=":C_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w1" to=":C_c0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w1" to="side_CN" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_EC" to=":C_w1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w2" to=":C_c1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w2" to="main_CE" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="side_SC" to=":C_w2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w3" to=":C_c2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w3" to="side_CS" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_WC" to=":C_w3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":E_w0" to="main_EC" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_CE" to=":E_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":N_w0" to="side_NC" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="side_CN" to=":N_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":S_w0" to="side_SC" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="side_CS" to=":S_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":W_w0" to="main_WC" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_CW" to=":W_w0" fromLane="0" toLane="0" dir="s" state="M"/>
</net>

<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T00:30:36.688163+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roundabout.nod.xml"/>
        <edge-files value="roundabout.edg.xml"/>
    </input>

    <output>
        <output-file value="roundabout.net.xml"/>
        <output.street-names value="false"/>
        <output.original-names value="false"/>
    </output>

    <processing>
        <geometry.remove value="false"/>
        <offset.disable-normalization value="true"/>
        <roundabouts.guess value="false"/>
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

    <location netOffset="0.00,0.00" convBoundary="28.00,28.00,372.00,372.00" origBoundary="28.00,28.00,372.00,372.00" projParameter="!"/>

    <edge id=":RE_0" function="internal">
        <lane id=":RE_0_0" index="0" speed="7.28" length="8.86" width="3.20" shape="227.20,201.60 225.06,201.93 223.29,202.91 221.90,204.56 220.88,206.86"/>
    </edge>
    <edge id=":RE_1" function="internal">
        <lane id=":RE_1_0" index="0" speed="7.28" length="8.86" width="3.20" shape="220.88,193.14 221.90,195.44 223.29,197.09 225.06,198.07 227.20,198.40"/>
    </edge>
    <edge id=":RE_2" function="internal">
        <lane id=":RE_2_0" index="0" speed="8.30" length="13.95" width="3.20" shape="220.88,193.14 221.73,196.62 222.01,200.00 221.73,203.38 220.88,206.86"/>
    </edge>
    <edge id=":RN_0" function="internal">
        <lane id=":RN_0_0" index="0" speed="7.28" length="8.86" width="3.20" shape="198.40,227.20 198.07,225.06 197.09,223.29 195.44,221.90 193.14,220.88"/>
    </edge>
    <edge id=":RN_1" function="internal">
        <lane id=":RN_1_0" index="0" speed="7.28" length="8.86" width="3.20" shape="206.86,220.88 204.56,221.90 202.91,223.29 201.93,225.06 201.60,227.20"/>
    </edge>
    <edge id=":RN_2" function="internal">
        <lane id=":RN_2_0" index="0" speed="8.30" length="13.95" width="3.20" shape="206.86,220.88 203.38,221.73 200.00,222.01 196.62,221.73 193.14,220.88"/>
    </edge>
    <edge id=":RS_0" function="internal">
        <lane id=":RS_0_0" index="0" speed="7.28" length="8.86" width="3.20" shape="201.60,172.80 201.93,174.94 202.91,176.71 204.56,178.10 206.86,179.12"/>
    </edge>
    <edge id=":RS_1" function="internal">
        <lane id=":RS_1_0" index="0" speed="7.28" length="8.86" width="3.20" shape="193.14,179.12 195.44,178.10 197.09,176.71 198.07,174.94 198.40,172.80"/>
    </edge>
    <edge id=":RS_2" function="internal">
        <lane id=":RS_2_0" index="0" speed="8.30" length="13.95" width="3.20" shape="193.14,179.12 196.62,178.27 200.00,177.99 203.38,178.27 206.86,179.12"/>
    </edge>
    <edge id=":RW_0" function="internal">
        <lane id=":RW_0_0" index="0" speed="7.28" length="8.86" width="3.20" shape="179.12,206.86 178.10,204.56 176.71,202.91 174.94,201.93 172.80,201.60"/>
    </edge>
    <edge id=":RW_1" function="internal">
        <lane id=":RW_1_0" index="0" speed="8.30" length="13.95" width="3.20" shape="179.12,206.86 178.27,203.38 177.99,200.00 178.27,196.62 179.12,193.14"/>
    </edge>
    <edge id=":RW_2" function="internal">
        <lane id=":RW_2_0" index="0" speed="7.28" length="8.86" width="3.20" shape="172.80,198.40 174.94,198.07 176.71,197.09 178.10,195.44 179.12,193.14"/>
    </edge>

    <edge id="E_in" from="E" to="RE" priority="2">
        <lane id="E_in_0" index="0" speed="8.30" length="144.80" width="3.20" shape="372.00,201.60 227.20,201.60"/>
    </edge>
    <edge id="E_out" from="RE" to="E" priority="2">
        <lane id="E_out_0" index="0" speed="8.30" length="144.80" width="3.20" shape="227.20,198.40 372.00,198.40"/>
    </edge>
    <edge id="N_in" from="N" to="RN" priority="2">
        <lane id="N_in_0" index="0" speed="8.30" length="144.80" width="3.20" shape="198.40,372.00 198.40,227.20"/>
    </edge>
    <edge id="N_out" from="RN" to="N" priority="2">
        <lane id="N_out_0" index="0" speed="8.30" length="144.80" width="3.20" shape="201.60,227.20 201.60,372.00"/>
    </edge>
    <edge id="S_in" from="S" to="RS" priority="2">
        <lane id="S_in_0" index="0" speed="8.30" length="144.80" width="3.20" shape="201.60,28.00 201.60,172.80"/>
    </edge>
    <edge id="S_out" from="RS" to="S" priority="2">
        <lane id="S_out_0" index="0" speed="8.30" length="144.80" width="3.20" shape="198.40,172.80 198.40,28.00"/>
    </edge>
    <edge id="W_in" from="W" to="RW" priority="2">
        <lane id="W_in_0" index="0" speed="8.30" length="144.80" width="3.20" shape="28.00,198.40 172.80,198.40"/>
    </edge>
    <edge id="W_out" from="RW" to="W" priority="2">
        <lane id="W_out_0" index="0" speed="8.30" length="144.80" width="3.20" shape="172.80,201.60 28.00,201.60"/>
    </edge>
    <edge id="ring_EN" from="RE" to="RN" priority="3" spreadType="center" shape="222.00,200.00 221.92,201.92 221.67,203.82 221.25,205.69 220.67,207.52 219.94,209.30 219.05,211.00 218.02,212.62 216.85,214.14 215.56,215.56 214.14,216.85 212.62,218.02 211.00,219.05 209.30,219.94 207.52,220.67 205.69,221.25 203.82,221.67 201.92,221.92 200.00,222.00">
        <lane id="ring_EN_0" index="0" speed="8.30" length="20.58" width="3.20" shape="220.88,206.86 220.67,207.52 219.94,209.30 219.05,211.00 218.02,212.62 216.85,214.14 215.56,215.56 214.14,216.85 212.62,218.02 211.00,219.05 209.30,219.94 207.52,220.67 206.86,220.88"/>
    </edge>
    <edge id="ring_NW" from="RN" to="RW" priority="3" spreadType="center" shape="200.00,222.00 198.08,221.92 196.18,221.67 194.31,221.25 192.48,220.67 190.70,219.94 189.00,219.05 187.38,218.02 185.86,216.85 184.44,215.56 183.15,214.14 181.98,212.62 180.95,211.00 180.06,209.30 179.33,207.52 178.75,205.69 178.33,203.82 178.08,201.92 178.00,200.00">
        <lane id="ring_NW_0" index="0" speed="8.30" length="20.58" width="3.20" shape="193.14,220.88 192.48,220.67 190.70,219.94 189.00,219.05 187.38,218.02 185.86,216.85 184.44,215.56 183.15,214.14 181.98,212.62 180.95,211.00 180.06,209.30 179.33,207.52 179.12,206.86"/>
    </edge>
    <edge id="ring_SE" from="RS" to="RE" priority="3" spreadType="center" shape="200.00,178.00 201.92,178.08 203.82,178.33 205.69,178.75 207.52,179.33 209.30,180.06 211.00,180.95 212.62,181.98 214.14,183.15 215.56,184.44 216.85,185.86 218.02,187.38 219.05,189.00 219.94,190.70 220.67,192.48 221.25,194.31 221.67,196.18 221.92,198.08 222.00,200.00">
        <lane id="ring_SE_0" index="0" speed="8.30" length="20.58" width="3.20" shape="206.86,179.12 207.52,179.33 209.30,180.06 211.00,180.95 212.62,181.98 214.14,183.15 215.56,184.44 216.85,185.86 218.02,187.38 219.05,189.00 219.94,190.70 220.67,192.48 220.88,193.14"/>
    </edge>
    <edge id="ring_WS" from="RW" to="RS" priority="3" spreadType="center" shape="178.00,200.00 178.08,198.08 178.33,196.18 178.75,194.31 179.33,192.48 180.06,190.70 180.95,189.00 181.98,187.38 183.15,185.86 184.44,184.44 185.86,183.15 187.38,181.98 189.00,180.95 190.70,180.06 192.48,179.33 194.31,178.75 196.18,178.33 198.08,178.08 200.00,178.00">
        <lane id="ring_WS_0" index="0" speed="8.30" length="20.58" width="3.20" shape="179.12,193.14 179.33,192.48 180.06,190.70 180.95,189.00 181.98,187.38 183.15,185.86 184.44,184.44 185.86,183.15 187.38,181.98 189.00,180.95 190.70,180.06 192.48,179.33 193.14,179.12"/>
    </edge>

    <junction id="E" type="dead_end" x="372.00" y="200.00" incLanes="E_out_0" intLanes="" shape="372.00,200.00 372.00,196.80 372.00,200.00"/>
    <junction id="N" type="dead_end" x="200.00" y="372.00" incLanes="N_out_0" intLanes="" shape="200.00,372.00 203.20,372.00 200.00,372.00"/>
    <junction id="RE" type="priority" x="222.00" y="200.00" incLanes="E_in_0 ring_SE_0" intLanes=":RE_0_0 :RE_1_0 :RE_2_0" shape="227.20,203.20 227.20,196.80 225.13,196.38 224.29,195.87 223.58,195.14 222.99,194.20 222.53,193.06 219.23,193.22 220.08,196.02 220.59,198.17 220.76,200.00 220.59,201.83 220.08,203.98 219.23,206.78 222.53,206.94 223.58,204.86 224.29,204.13 225.13,203.62 226.10,203.30">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="RN" type="priority" x="200.00" y="222.00" incLanes="N_in_0 ring_EN_0" intLanes=":RN_0_0 :RN_1_0 :RN_2_0" shape="196.80,227.20 203.20,227.20 203.62,225.13 204.13,224.29 204.86,223.58 205.80,222.99 206.94,222.53 206.78,219.23 203.98,220.08 201.83,220.59 200.00,220.76 198.17,220.59 196.02,220.08 193.22,219.23 193.06,222.53 195.14,223.58 195.87,224.29 196.38,225.13 196.70,226.10">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="RS" type="priority" x="200.00" y="178.00" incLanes="S_in_0 ring_WS_0" intLanes=":RS_0_0 :RS_1_0 :RS_2_0" shape="206.78,180.77 206.94,177.47 204.86,176.42 204.13,175.71 203.62,174.87 203.30,173.90 203.20,172.80 196.80,172.80 196.38,174.87 195.87,175.71 195.14,176.42 194.20,177.01 193.06,177.47 193.22,180.77 196.02,179.92 198.17,179.41 200.00,179.24 201.83,179.41 203.98,179.92">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="RW" type="priority" x="178.00" y="200.00" incLanes="ring_NW_0 W_in_0" intLanes=":RW_0_0 :RW_1_0 :RW_2_0" shape="177.47,206.94 180.77,206.78 179.92,203.98 179.41,201.83 179.24,200.00 179.41,198.17 179.92,196.02 180.77,193.22 177.47,193.06 176.42,195.14 175.71,195.87 174.87,196.38 173.90,196.70 172.80,196.80 172.80,203.20 174.87,203.62 175.71,204.13 176.42,204.86 177.01,205.80">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="100" cont="0"/>
        <request index="2" response="010" foes="010" cont="0"/>
    </junction>
    <junction id="S" type="dead_end" x="200.00" y="28.00" incLanes="S_out_0" intLanes="" shape="200.00,28.00 196.80,28.00 200.00,28.00"/>
    <junction id="W" type="dead_end" x="28.00" y="200.00" incLanes="W_out_0" intLanes="" shape="28.00,200.00 28.00,203.20 28.00,200.00"/>

    <connection from="E_in" to="ring_EN" fromLane="0" toLane="0" via=":RE_0_0" dir="r" state="m" visibility="9.00"/>
    <connection from="N_in" to="ring_NW" fromLane="0" toLane="0" via=":RN_0_0" dir="r" state="m" visibility="9.00"/>
    <connection from="S_in" to="ring_SE" fromLane="0" toLane="0" via=":RS_0_0" dir="r" state="m" visibility="9.00"/>
    <connection from="W_in" to="ring_WS" fromLane="0" toLane="0" via=":RW_2_0" dir="r" state="m" visibility="9.00"/>
    <connection from="ring_EN" to="N_out" fromLane="0" toLane="0" via=":RN_1_0" dir="r" state="M"/>
    <connection from="ring_EN" to="ring_NW" fromLane="0" toLane="0" via=":RN_2_0" dir="s" state="M"/>
    <connection from="ring_NW" to="W_out" fromLane="0" toLane="0" via=":RW_0_0" dir="r" state="M"/>
    <connection from="ring_NW" to="ring_WS" fromLane="0" toLane="0" via=":RW_1_0" dir="s" state="M"/>
    <connection from="ring_SE" to="E_out" fromLane="0" toLane="0" via=":RE_1_0" dir="r" state="M"/>
    <connection from="ring_SE" to="ring_EN" fromLane="0" toLane="0" via=":RE_2_0" dir="s" state="M"/>
    <connection from="ring_WS" to="S_out" fromLane="0" toLane="0" via=":RS_1_0" dir="r" state="M"/>
    <connection from="ring_WS" to="ring_SE" fromLane="0" toLane="0" via=":RS_2_0" dir="s" state="M"/>

    <connection from=":RE_0" to="ring_EN" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RE_1" to="E_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RE_2" to="ring_EN" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":RN_0" to="ring_NW" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RN_1" to="N_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RN_2" to="ring_NW" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":RS_0" to="ring_SE" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RS_1" to="S_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RS_2" to="ring_SE" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":RW_0" to="W_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":RW_1" to="ring_WS" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":RW_2" to="ring_WS" fromLane="0" toLane="0" dir="r" state="M"/>

    <roundabout nodes="RE RN RS RW" edges="ring_EN ring_NW ring_SE ring_WS"/>

</net>

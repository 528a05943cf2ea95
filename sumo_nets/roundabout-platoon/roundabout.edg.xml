<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP2 roundabout. Ring edges run counter-clockwise (right-hand traffic); their shape
     has a point every 5 degrees on the 22 m circle. Arms are two-way, 150 m each. -->
<edges>
    <edge id="ring_WS" from="RW" to="RS" numLanes="1" speed="8.30" priority="3" width="3.20" spreadType="center"
          shape="178.00,200.00 178.08,198.08 178.33,196.18 178.75,194.31 179.33,192.48 180.06,190.70 180.95,189.00 181.98,187.38 183.15,185.86 184.44,184.44 185.86,183.15 187.38,181.98 189.00,180.95 190.70,180.06 192.48,179.33 194.31,178.75 196.18,178.33 198.08,178.08 200.00,178.00"/>
    <edge id="ring_SE" from="RS" to="RE" numLanes="1" speed="8.30" priority="3" width="3.20" spreadType="center"
          shape="200.00,178.00 201.92,178.08 203.82,178.33 205.69,178.75 207.52,179.33 209.30,180.06 211.00,180.95 212.62,181.98 214.14,183.15 215.56,184.44 216.85,185.86 218.02,187.38 219.05,189.00 219.94,190.70 220.67,192.48 221.25,194.31 221.67,196.18 221.92,198.08 222.00,200.00"/>
    <edge id="ring_EN" from="RE" to="RN" numLanes="1" speed="8.30" priority="3" width="3.20" spreadType="center"
          shape="222.00,200.00 221.92,201.92 221.67,203.82 221.25,205.69 220.67,207.52 219.94,209.30 219.05,211.00 218.02,212.62 216.85,214.14 215.56,215.56 214.14,216.85 212.62,218.02 211.00,219.05 209.30,219.94 207.52,220.67 205.69,221.25 203.82,221.67 201.92,221.92 200.00,222.00"/>
    <edge id="ring_NW" from="RN" to="RW" numLanes="1" speed="8.30" priority="3" width="3.20" spreadType="center"
          shape="200.00,222.00 198.08,221.92 196.18,221.67 194.31,221.25 192.48,220.67 190.70,219.94 189.00,219.05 187.38,218.02 185.86,216.85 184.44,215.56 183.15,214.14 181.98,212.62 180.95,211.00 180.06,209.30 179.33,207.52 178.75,205.69 178.33,203.82 178.08,201.92 178.00,200.00"/>
    <edge id="W_in" from="W" to="RW" numLanes="1" speed="8.30" priority="2" width="3.20"/>
    <edge id="W_out" from="RW" to="W" numLanes="1" speed="8.30" priority="2" width="3.20"/>
    <edge id="S_in" from="S" to="RS" numLanes="1" speed="8.30" priority="2" width="3.20"/>
    <edge id="S_out" from="RS" to="S" numLanes="1" speed="8.30" priority="2" width="3.20"/>
    <edge id="E_in" from="E" to="RE" numLanes="1" speed="8.30" priority="2" width="3.20"/>
    <edge id="E_out" from="RE" to="E" numLanes="1" speed="8.30" priority="2" width="3.20"/>
    <edge id="N_in" from="N" to="RN" numLanes="1" speed="8.30" priority="2" width="3.20"/>
    <edge id="N_out" from="RN" to="N" numLanes="1" speed="8.30" priority="2" width="3.20"/>
    <roundabout nodes="RW RS RE RN" edges="ring_WS ring_SE ring_EN ring_NW"/>
</edges>

<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP4 roadwork bollards closing lane 0 of "works" (x = 200..360 m): a 30 m taper-in from
     the right edge of lane 0 (y = -3.5) to 0.2 m inside the lane 0 / lane 1 boundary
     (y = -0.2), 100 m along it, and a 30 m taper-out; about 3 m apart. Static objects
     only: SUMO traffic keeps off lane 0 because the lane disallows all vehicles. -->
<additional>
    <poi id="bollard_0" type="bollard" x="200.00" y="-3.50" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_1" type="bollard" x="203.00" y="-3.17" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_2" type="bollard" x="206.00" y="-2.84" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_3" type="bollard" x="209.00" y="-2.51" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_4" type="bollard" x="212.00" y="-2.18" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_5" type="bollard" x="215.00" y="-1.85" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_6" type="bollard" x="218.00" y="-1.52" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_7" type="bollard" x="221.00" y="-1.19" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_8" type="bollard" x="224.00" y="-0.86" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_9" type="bollard" x="227.00" y="-0.53" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_10" type="bollard" x="230.00" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_11" type="bollard" x="233.03" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_12" type="bollard" x="236.06" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_13" type="bollard" x="239.09" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_14" type="bollard" x="242.12" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_15" type="bollard" x="245.15" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_16" type="bollard" x="248.18" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_17" type="bollard" x="251.21" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_18" type="bollard" x="254.24" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_19" type="bollard" x="257.27" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_20" type="bollard" x="260.30" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_21" type="bollard" x="263.33" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_22" type="bollard" x="266.36" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_23" type="bollard" x="269.39" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_24" type="bollard" x="272.42" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_25" type="bollard" x="275.45" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_26" type="bollard" x="278.48" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_27" type="bollard" x="281.52" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_28" type="bollard" x="284.55" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_29" type="bollard" x="287.58" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_30" type="bollard" x="290.61" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_31" type="bollard" x="293.64" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_32" type="bollard" x="296.67" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_33" type="bollard" x="299.70" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_34" type="bollard" x="302.73" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_35" type="bollard" x="305.76" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_36" type="bollard" x="308.79" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_37" type="bollard" x="311.82" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_38" type="bollard" x="314.85" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_39" type="bollard" x="317.88" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_40" type="bollard" x="320.91" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_41" type="bollard" x="323.94" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_42" type="bollard" x="326.97" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_43" type="bollard" x="330.00" y="-0.20" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_44" type="bollard" x="333.00" y="-0.53" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_45" type="bollard" x="336.00" y="-0.86" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_46" type="bollard" x="339.00" y="-1.19" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_47" type="bollard" x="342.00" y="-1.52" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_48" type="bollard" x="345.00" y="-1.85" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_49" type="bollard" x="348.00" y="-2.18" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_50" type="bollard" x="351.00" y="-2.51" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_51" type="bollard" x="354.00" y="-2.84" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_52" type="bollard" x="357.00" y="-3.17" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
    <poi id="bollard_53" type="bollard" x="360.00" y="-3.50" color="1,0.5,0" layer="2">
        <param key="radius" value="0.15"/>
    </poi>
</additional>

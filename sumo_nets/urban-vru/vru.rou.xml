<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP1 urban-vru: pedestrians, cyclists and light car traffic. The ego "EGO" is not here: the
     co-simulator adds it at run time (main_WC -> main_CE, W->E, 8.3 m/s). Pedestrians cross the
     main street on the zebra over its west arm at C (:C_c3, x = 142.8..146.8 m), which is the
     first crossing on the ego's path; ped_1 and ped_2 are timed to be on it at t = 15-20 s. -->
<routes>
    <vType id="walker" vClass="pedestrian" length="0.30" width="0.60" maxSpeed="1.30"
           desiredMaxSpeed="1.30" speedFactor="1.0" speedDev="0.0" color="0,0.4,1">
        <param key="v2x" value="false"/>
    </vType>
    <vType id="cyclist" vClass="bicycle" length="1.70" width="0.65" maxSpeed="8.00"
           desiredMaxSpeed="4.50" speedFactor="1.0" speedDev="0.0" accel="1.2" decel="3.0"
           sigma="0.0" color="1,0.8,0">
        <param key="v2x" value="false"/>
    </vType>
    <vType id="car" vClass="passenger" length="4.50" width="1.80" maxSpeed="13.89"
           speedFactor="1.0" speedDev="0.0" sigma="0.5" color="0.6,0.6,0.6">
        <param key="v2x" value="false"/>
    </vType>

    <route id="main_EW" edges="main_EC main_CW"/>
    <route id="main_WE" edges="main_WC main_CE"/>
    <route id="side_SN" edges="side_SC side_CN"/>
    <route id="side_NS" edges="side_NC side_CS"/>

    <!-- Sorted by departure time. -->
    <!-- Cyclist ahead of the ego in its direction: it clears the zebra at t ~ 11.5 s, before the
         pedestrians step on, and the ego catches up with it on main_CE. -->
    <vehicle id="cyc_1" type="cyclist" route="main_WE" depart="0.00" departPos="95" departSpeed="max"/>
    <flow id="side_cyc_SN" type="cyclist" route="side_SN" begin="0" end="120" period="30"
          departSpeed="max"/>
    <!-- Persons timed to be on the west zebra when the ego reaches it (free-flow ego at the stop
         line at t ~ 16.6 s): ped_1 walks south->north, ped_2 north->south. -->
    <person id="ped_1" type="walker" depart="1.50" departPos="131">
        <walk from="main_WC" to="main_CW" arrivalPos="14"/>
    </person>
    <flow id="cars_EW" type="car" route="main_EW" begin="2" end="120" period="30" departSpeed="max"/>
    <person id="ped_2" type="walker" depart="2.30" departPos="12.5">
        <walk from="main_CW" to="main_WC" arrivalPos="128"/>
    </person>
    <flow id="side_cyc_NS" type="cyclist" route="side_NS" begin="5" end="120" period="45"
          departSpeed="max"/>
    <!-- Steady pedestrian streams over the west zebra, both ways: 2 x 180 = 360 persons/h. -->
    <personFlow id="peds_SN" type="walker" begin="10" end="120" period="20" departPos="128">
        <walk from="main_WC" to="main_CW" arrivalPos="14"/>
    </personFlow>
    <flow id="cyc_WE" type="cyclist" route="main_WE" begin="12" end="120" period="40"
          departSpeed="max"/>
    <personFlow id="peds_NS" type="walker" begin="20" end="120" period="20" departPos="14">
        <walk from="main_CW" to="main_WC" arrivalPos="128"/>
    </personFlow>
</routes>

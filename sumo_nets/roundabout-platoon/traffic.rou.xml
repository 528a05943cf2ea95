<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP2 roundabout-platoon: SUMO-controlled traffic. The platoon egos P1, P2, P3 are not here:
     the co-simulator adds them at run time from scenario.toml (W_in -> ring -> E_out).
     V1 (not connected) enters from the south arm into the gap between P1 and P2 and splits
     the platoon. Background flows on the N and E arms only take right turns or the N->W
     quarter, which never merge into the platoon's path. -->
<routes>
    <vType id="connected" vClass="passenger" length="4.50" width="1.80" maxSpeed="13.89"
           accel="2.6" decel="4.5" sigma="0.0" speedFactor="1.0" speedDev="0.0" color="0,0.6,0">
        <param key="v2x" value="true"/>
    </vType>
    <vType id="unconnected" vClass="passenger" length="4.50" width="1.80" maxSpeed="13.89"
           accel="2.6" decel="4.5" sigma="0.0" speedFactor="1.0" speedDev="0.0" color="0.8,0,0"
           jmTimegapMinor="0" impatience="1">
        <param key="v2x" value="false"/>
    </vType>
    <vType id="background" vClass="passenger" length="4.50" width="1.80" maxSpeed="13.89"
           accel="2.6" decel="4.5" sigma="0.5" speedFactor="1.0" speedDev="0.0" color="0.6,0.6,0.6">
        <param key="v2x" value="false"/>
    </vType>

    <route id="N_to_W" edges="N_in ring_NW W_out"/>
    <route id="E_to_N" edges="E_in ring_EN N_out"/>
    <route id="E_to_W" edges="E_in ring_EN ring_NW W_out"/>
    <route id="S_to_E" edges="S_in ring_SE E_out"/>

    <!-- Sorted by departure time. Background flows have deterministic headways:
         120 + 120 + 90 = 330 veh/h; CV1-CV3 are connected (CAM/CPM/DENM senders). -->
    <flow id="bg_NW" type="background" route="N_to_W" begin="0" end="180" period="30"
          departLane="best" departSpeed="max"/>
    <vehicle id="CV2" type="connected" route="E_to_N" depart="2.00" departSpeed="max"/>
    <vehicle id="CV1" type="connected" route="N_to_W" depart="4.00" departSpeed="max"/>
    <vehicle id="CV3" type="connected" route="E_to_W" depart="8.00" departSpeed="max"/>
    <flow id="bg_EN" type="background" route="E_to_N" begin="10" end="180" period="30"
          departLane="best" departSpeed="max"/>
    <!-- The outside vehicle that cuts into the platoon: it reaches the south entry just as P1
         passes there (after P1 has yielded at the west entry) and (jmTimegapMinor 0,
         impatience 1) takes the gap in front of P2. Timed against the platoon-leader /
         platoon-follower egos of scenario.toml. -->
    <vehicle id="V1" type="unconnected" route="S_to_E" depart="16.00" departPos="10" departSpeed="max"/>
    <flow id="bg_EW" type="background" route="E_to_W" begin="25" end="180" period="40"
          departLane="best" departSpeed="max"/>
</routes>

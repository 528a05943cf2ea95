<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP4 roadworks: background traffic on both lanes from the start. Vehicles on lane 0 merge
     left on "approach" (at x ~ 130-145 m with lcStrategic 0.1) because works lane 0 is closed. The ego "EGO" is not here: the
     co-simulator adds it at run time on lane 0 of "approach" (approach -> works -> exit). -->
<routes>
    <vType id="car" vClass="passenger" length="4.50" width="1.80" maxSpeed="13.89"
           accel="2.6" decel="4.5" sigma="0.5" speedFactor="1.0" speedDev="0.0" color="0.6,0.6,0.6"
           lcStrategic="0.1">
        <param key="v2x" value="false"/>
    </vType>
    <route id="through" edges="approach works exit"/>
    <!-- Deterministic headways: 300 veh/h on lane 1 + 200 veh/h on lane 0. -->
    <flow id="bg_lane1" type="car" route="through" begin="0" end="180" period="12"
          departLane="1" departPos="0" departSpeed="max"/>
    <flow id="bg_lane0" type="car" route="through" begin="4" end="180" period="18"
          departLane="0" departPos="0" departSpeed="max"/>
</routes>

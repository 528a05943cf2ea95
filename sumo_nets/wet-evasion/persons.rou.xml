<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP8 wet-evasion: one careless pedestrian who walks out from behind the parked van and
     crosses the road south->north on the mid-block crossing at x = 250 m without looking
     (jmIgnoreFoeProb 1: it ignores the approaching ego although vehicles have priority).
     It steps onto the ego's lane when the ego (x = 10 m at t = 0, 13.89 m/s) is ~27 m away. -->
<routes>
    <vType id="careless_pedestrian" vClass="pedestrian" length="0.30" width="0.60"
           maxSpeed="1.50" desiredMaxSpeed="1.50" speedFactor="1.0" speedDev="0.0"
           jmIgnoreFoeProb="1" jmIgnoreFoeSpeed="50" color="0,0.4,1">
        <param key="v2x" value="false"/>
    </vType>
    <person id="PED" type="careless_pedestrian" depart="12.35" departPos="246.50">
        <walk from="WM" to="MW" arrivalPos="6.00"/>
    </person>
</routes>

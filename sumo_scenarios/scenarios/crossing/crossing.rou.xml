<?xml version="1.0" encoding="UTF-8"?>
<!-- Unsignalised priority crossing (no traffic light): 600 veh/h each way on the major road,
     150 veh/h each way on the minor road, straight on and turning, every car driven by the
     server. The minor road must yield (SUMO link state "m"): the bridge's right-of-way check,
     since SUMO's own is off for driven vehicles. Collisions inside the junction are checked. -->
<routes>
    <vType id="car" length="4.7" minGap="2.0" carFollowModel="IDM" accel="1.4" decel="2.0" tau="1.5"
           delta="4" stepping="0.5" speedFactor="1" speedDev="0" maxSpeed="30" emergencyDecel="9">
        <param key="platoon.driven" value="true"/>
    </vType>
    <flow id="we" type="car" begin="0" end="600" vehsPerHour="540" from="wc" to="ce" departSpeed="desired"/>
    <flow id="ew" type="car" begin="0" end="600" vehsPerHour="540" from="ec" to="cw" departSpeed="desired"/>
    <flow id="wn" type="car" begin="0" end="600" vehsPerHour="60" from="wc" to="cn" departSpeed="desired"/>
    <flow id="es" type="car" begin="0" end="600" vehsPerHour="60" from="ec" to="cs" departSpeed="desired"/>
    <flow id="sn" type="car" begin="0" end="600" vehsPerHour="120" from="sc" to="cn" departSpeed="desired"/>
    <flow id="ns" type="car" begin="0" end="600" vehsPerHour="120" from="nc" to="cs" departSpeed="desired"/>
    <flow id="se" type="car" begin="0" end="600" vehsPerHour="30" from="sc" to="ce" departSpeed="desired"/>
    <flow id="nw" type="car" begin="0" end="600" vehsPerHour="30" from="nc" to="cw" departSpeed="desired"/>
</routes>

<?xml version="1.0" encoding="UTF-8"?>
<!-- A 3-lane freeway with an on-ramp and a 300 m acceleration lane. Cars (marked as driven by the
     server) and trucks (always SUMO's Krauss) on the main road, cars on the ramp. -->
<routes>
    <vType id="car" length="4.7" minGap="2.0" carFollowModel="IDM" accel="1.4" decel="2.0" tau="1.5"
           delta="4" stepping="0.5" speedFactor="1" speedDev="0" maxSpeed="30" emergencyDecel="9">
        <param key="platoon.driven" value="true"/>
    </vType>
    <vType id="truck" vClass="truck" length="12.0" minGap="2.5" accel="0.8" decel="4.0" sigma="0.3"
           maxSpeed="25" speedDev="0.05"/>
    <route id="main" edges="up acc down"/>
    <route id="merge" edges="ramp acc down"/>
    <flow id="main_cars" type="car" route="main" begin="0" end="600" vehsPerHour="3000"
          departLane="best" departSpeed="desired" departPos="base"/>
    <flow id="main_trucks" type="truck" route="main" begin="0" end="600" vehsPerHour="300"
          departLane="random" departSpeed="desired"/>
    <flow id="ramp_cars" type="car" route="merge" begin="0" end="600" vehsPerHour="700"
          departLane="0" departSpeed="desired"/>
</routes>

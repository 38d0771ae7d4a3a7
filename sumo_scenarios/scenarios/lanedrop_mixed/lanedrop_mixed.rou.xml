<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane drop, mixed driven fleet: the network and demand of `lanedrop` (3 lanes to 2, 2400 cars/h
     + 300 trucks/h, random lanes), but the trucks are ALSO marked as driven by the server. Their
     SUMO model is the IDM with truck parameters (accel 0.8, decel 4.0, tau 1.5, minGap 2.5,
     maxSpeed 25, length 12), so the sumo-only baseline is IDM throughout; driven, it shows how a
     model trained on cars copes with 12 m vehicles both as followers and as leaders. -->
<routes>
    <vType id="car" length="4.7" minGap="2.0" carFollowModel="IDM" accel="1.4" decel="2.0" tau="1.5"
           delta="4" stepping="0.5" speedFactor="1" speedDev="0" maxSpeed="30" emergencyDecel="9">
        <param key="platoon.driven" value="true"/>
    </vType>
    <vType id="truck" vClass="truck" length="12.0" minGap="2.5" carFollowModel="IDM" accel="0.8"
           decel="4.0" tau="1.5" delta="4" stepping="0.5" speedFactor="1" speedDev="0" maxSpeed="25"
           emergencyDecel="7">
        <param key="platoon.driven" value="true"/>
    </vType>
    <route id="main" edges="up down"/>
    <flow id="cars" type="car" route="main" begin="0" end="600" vehsPerHour="2400"
          departLane="random" departSpeed="desired"/>
    <flow id="trucks" type="truck" route="main" begin="0" end="600" vehsPerHour="300"
          departLane="random" departSpeed="desired"/>
</routes>

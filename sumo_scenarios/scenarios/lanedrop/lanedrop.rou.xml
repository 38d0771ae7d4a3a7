<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane drop: a 3-lane freeway narrowing to 2 lanes at 2000 m (the rightmost lane ends), 3 km in
     all. 2400 cars/h (marked as driven by the server) and 300 trucks/h (always SUMO's Krauss),
     inserted on random lanes so that about a third of the traffic must merge: a bottleneck
     without on-ramp traffic, to see how the driven cars handle merging and being merged into. -->
<routes>
    <vType id="car" length="4.7" minGap="2.0" carFollowModel="IDM" accel="1.4" decel="2.0" tau="1.5"
           delta="4" stepping="0.5" speedFactor="1" speedDev="0" maxSpeed="30" emergencyDecel="9">
        <param key="platoon.driven" value="true"/>
    </vType>
    <vType id="truck" vClass="truck" length="12.0" minGap="2.5" accel="0.8" decel="4.0" sigma="0.3"
           maxSpeed="25" speedDev="0.05"/>
    <route id="main" edges="up down"/>
    <flow id="cars" type="car" route="main" begin="0" end="600" vehsPerHour="2400"
          departLane="random" departSpeed="desired"/>
    <flow id="trucks" type="truck" route="main" begin="0" end="600" vehsPerHour="300"
          departLane="random" departSpeed="desired"/>
</routes>

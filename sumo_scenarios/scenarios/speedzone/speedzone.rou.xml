<?xml version="1.0" encoding="UTF-8"?>
<!-- Speed zone: a 30 m/s road drops to 16.67 m/s, then a right turn (internal lane ~7 m/s). Cars
     (speedFactor spread 0.1, maxSpeed 40: the road's limit is what binds) driven by the server,
     Krauss trucks; SUMO's own vehicles slow down before each lower limit, and so must the
     learned ones. -->
<routes>
    <vType id="car" length="4.7" minGap="2.0" carFollowModel="IDM" accel="1.4" decel="2.0" tau="1.5"
           delta="4" stepping="0.5" speedDev="0.1" maxSpeed="40" emergencyDecel="9">
        <param key="platoon.driven" value="true"/>
    </vType>
    <vType id="truck" vClass="truck" length="12.0" minGap="2.5" accel="0.8" decel="4.0" sigma="0.3"
           maxSpeed="25" speedDev="0.05"/>
    <flow id="cars" type="car" begin="0" end="600" vehsPerHour="1200" from="ab" to="cd"
          departLane="random" departSpeed="desired"/>
    <flow id="trucks" type="truck" begin="0" end="600" vehsPerHour="120" from="ab" to="cd"
          departLane="random" departSpeed="desired"/>
</routes>

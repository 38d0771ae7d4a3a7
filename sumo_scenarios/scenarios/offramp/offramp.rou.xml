<?xml version="1.0" encoding="UTF-8"?>
<!-- Off-ramp: 4200 cars/h, 1200 of them leaving by the exit, and 400 trucks/h going on, inserted
     on random lanes, so that exiting cars must cross to the rightmost lane through the traffic
     in 1.5 km. The cars are SUMO's default Krauss cars (decel 4.5 m/s², minGap 2.5 m, sigma
     0.5 when SUMO drives them), driven by the server; the trucks are 16.5 m articulated trucks
     under SUMO's Krauss. -->
<routes>
    <vType id="car" length="4.5" minGap="2.5" accel="2.6" decel="4.5" sigma="0.5" maxSpeed="40"
           speedDev="0.1">
        <param key="platoon.driven" value="true"/>
    </vType>
    <vType id="truck" vClass="truck" length="16.5" minGap="3" accel="1.0" decel="4.0"
           maxSpeed="25" speedDev="0.05"/>
    <flow id="through" type="car" begin="0" end="600" vehsPerHour="3000" from="ab" to="bc"
          departLane="random" departSpeed="desired"/>
    <flow id="exit" type="car" begin="0" end="600" vehsPerHour="1200" from="ab" to="br"
          departLane="random" departSpeed="desired"/>
    <flow id="trucks" type="truck" begin="0" end="600" vehsPerHour="400" from="ab" to="bc"
          departLane="random" departSpeed="desired"/>
</routes>

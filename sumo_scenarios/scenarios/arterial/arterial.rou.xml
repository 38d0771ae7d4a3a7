<?xml version="1.0" encoding="UTF-8"?>
<!-- Urban arterial: 2 km, 2 lanes per direction, 4 signalised intersections (fixed-time, 60 s
     cycle), 50 km/h. Cars only, all marked as driven by the server; maxSpeed 30 so that the road's
     speed limit (13.89 m/s on the arterial, 8.33 m/s on the side streets) is what binds.
     800 veh/h per direction end to end along the arterial and 200 veh/h straight across on each of
     the 8 side-street approaches, so every light serves the side streets and the arterial stops
     at red: queues, stop lines and start-up from rest, which the freeway scenarios never show. -->
<routes>
    <vType id="car" length="4.7" minGap="2.0" carFollowModel="IDM" accel="1.4" decel="2.0" tau="1.5"
           delta="4" stepping="0.5" speedFactor="1" speedDev="0" maxSpeed="30" emergencyDecel="9">
        <param key="platoon.driven" value="true"/>
    </vType>
    <route id="eastbound" edges="eb0 eb1 eb2 eb3 eb4"/>
    <route id="westbound" edges="wb0 wb1 wb2 wb3 wb4"/>
    <route id="southbound1" edges="n1_in s1_out"/>
    <route id="northbound1" edges="s1_in n1_out"/>
    <route id="southbound2" edges="n2_in s2_out"/>
    <route id="northbound2" edges="s2_in n2_out"/>
    <route id="southbound3" edges="n3_in s3_out"/>
    <route id="northbound3" edges="s3_in n3_out"/>
    <route id="southbound4" edges="n4_in s4_out"/>
    <route id="northbound4" edges="s4_in n4_out"/>
    <flow id="eb" type="car" route="eastbound" begin="0" end="600" vehsPerHour="800"
          departLane="random" departSpeed="desired"/>
    <flow id="wb" type="car" route="westbound" begin="0" end="600" vehsPerHour="800"
          departLane="random" departSpeed="desired"/>
    <flow id="sb1" type="car" route="southbound1" begin="0" end="600" vehsPerHour="200" departLane="best" departSpeed="desired"/>
    <flow id="nb1" type="car" route="northbound1" begin="0" end="600" vehsPerHour="200" departLane="best" departSpeed="desired"/>
    <flow id="sb2" type="car" route="southbound2" begin="0" end="600" vehsPerHour="200" departLane="best" departSpeed="desired"/>
    <flow id="nb2" type="car" route="northbound2" begin="0" end="600" vehsPerHour="200" departLane="best" departSpeed="desired"/>
    <flow id="sb3" type="car" route="southbound3" begin="0" end="600" vehsPerHour="200" departLane="best" departSpeed="desired"/>
    <flow id="nb3" type="car" route="northbound3" begin="0" end="600" vehsPerHour="200" departLane="best" departSpeed="desired"/>
    <flow id="sb4" type="car" route="southbound4" begin="0" end="600" vehsPerHour="200" departLane="best" departSpeed="desired"/>
    <flow id="nb4" type="car" route="northbound4" begin="0" end="600" vehsPerHour="200" departLane="best" departSpeed="desired"/>
</routes>

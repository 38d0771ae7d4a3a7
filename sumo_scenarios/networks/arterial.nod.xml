<?xml version="1.0" encoding="UTF-8"?>
<!-- Urban arterial: a straight 2 km road, 2 lanes per direction, with 4 signalised intersections
     (J1..J4, 400 m apart, fixed-time programs built by netconvert) and a 200 m side street on
     each side of every intersection. The learned model meets red lights, queues and start-up
     waves, which the freeway scenarios never show. Nodes W and E end the arterial, Ni / Si the
     side streets north and south of Ji. -->
<nodes>
    <node id="W" x="0.0" y="0.0"/>
    <node id="E" x="2000.0" y="0.0"/>
    <node id="J1" x="400.0" y="0.0" type="traffic_light"/>
    <node id="J2" x="800.0" y="0.0" type="traffic_light"/>
    <node id="J3" x="1200.0" y="0.0" type="traffic_light"/>
    <node id="J4" x="1600.0" y="0.0" type="traffic_light"/>
    <node id="N1" x="400.0" y="200.0"/>
    <node id="S1" x="400.0" y="-200.0"/>
    <node id="N2" x="800.0" y="200.0"/>
    <node id="S2" x="800.0" y="-200.0"/>
    <node id="N3" x="1200.0" y="200.0"/>
    <node id="S3" x="1200.0" y="-200.0"/>
    <node id="N4" x="1600.0" y="200.0"/>
    <node id="S4" x="1600.0" y="-200.0"/>
</nodes>

<?xml version="1.0" encoding="UTF-8"?>
<!-- I-80-like straight freeway for replays: two parallel, unconnected 6-lane roads of 3 km.
     "hw" carries the platoons driven by the server, "hw_idm" the same platoons under SUMO's IDM.
     Lane index 0 is the rightmost; NGSIM lane 2 (second from the left) is index 4. -->
<nodes>
    <node id="A0" x="0.0" y="0.0"/>
    <node id="A1" x="3000.0" y="0.0"/>
    <node id="B0" x="0.0" y="-100.0"/>
    <node id="B1" x="3000.0" y="-100.0"/>
</nodes>

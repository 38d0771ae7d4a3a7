<?xml version="1.0" encoding="UTF-8"?>
<!-- 3-lane freeway with a single-lane on-ramp and a 300 m acceleration lane. -->
<nodes>
    <node id="start" x="0.0" y="0.0"/>
    <node id="merge" x="1500.0" y="0.0" type="priority"/>
    <node id="drop" x="1800.0" y="0.0" type="priority"/>
    <node id="end" x="3500.0" y="0.0"/>
    <node id="rampstart" x="1100.0" y="-60.0"/>
</nodes>

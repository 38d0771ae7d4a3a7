<?xml version="1.0" encoding="UTF-8"?>
<connections>
    <connection from="ramp" to="acc" fromLane="0" toLane="0"/>
    <connection from="up" to="acc" fromLane="0" toLane="1"/>
    <connection from="up" to="acc" fromLane="1" toLane="2"/>
    <connection from="up" to="acc" fromLane="2" toLane="3"/>
    <connection from="acc" to="down" fromLane="1" toLane="0"/>
    <connection from="acc" to="down" fromLane="2" toLane="1"/>
    <connection from="acc" to="down" fromLane="3" toLane="2"/>
</connections>

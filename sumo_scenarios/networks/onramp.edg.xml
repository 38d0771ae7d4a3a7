<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="up" from="start" to="merge" numLanes="3" speed="30.0" priority="3"/>
    <edge id="ramp" from="rampstart" to="merge" numLanes="1" speed="20.0" priority="1"/>
    <edge id="acc" from="merge" to="drop" numLanes="4" speed="30.0" priority="3"/>
    <edge id="down" from="drop" to="end" numLanes="3" speed="30.0" priority="3"/>
</edges>

<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane drop: 2000 m of 3 lanes, then 1000 m of 2 lanes, 30 m/s throughout (SUMO's IDM takes
     v0 = min(maxSpeed, speedFactor x lane speed) = 30 m/s for the cars). -->
<edges>
    <edge id="up" from="start" to="drop" numLanes="3" speed="30.0" priority="3"/>
    <edge id="down" from="drop" to="end" numLanes="2" speed="30.0" priority="3"/>
</edges>

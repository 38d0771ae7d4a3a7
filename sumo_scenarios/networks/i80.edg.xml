<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <!-- 30 m/s lane speed: SUMO's IDM takes v0 = min(maxSpeed, speedFactor x lane speed) = 30 m/s. -->
    <edge id="hw" from="A0" to="A1" numLanes="6" speed="30.0" width="3.7"/>
    <edge id="hw_idm" from="B0" to="B1" numLanes="6" speed="30.0" width="3.7"/>
</edges>

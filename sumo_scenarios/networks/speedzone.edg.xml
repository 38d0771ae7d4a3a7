<?xml version="1.0" encoding="UTF-8"?>
<!-- 2 lanes at 108 km/h, 2 lanes at 60 km/h, a 1-lane side road at 60 km/h reached by a right
     turn (netconvert limits the turn's internal lane to about 7 m/s). -->
<edges>
    <edge id="ab" from="A" to="B" numLanes="2" speed="30"/>
    <edge id="bc" from="B" to="C" numLanes="2" speed="16.67"/>
    <edge id="cd" from="C" to="D" numLanes="1" speed="16.67"/>
</edges>

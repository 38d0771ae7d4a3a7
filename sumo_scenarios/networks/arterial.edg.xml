<?xml version="1.0" encoding="UTF-8"?>
<!-- Urban arterial: eastbound eb0..eb4 and westbound wb0..wb4 (2 lanes, 13.89 m/s = 50 km/h,
     priority 3), side streets Ni/Si to and from Ji (1 lane, 8.33 m/s = 30 km/h, priority 1). -->
<edges>
    <edge id="eb0" from="W" to="J1" numLanes="2" speed="13.89" priority="3"/>
    <edge id="eb1" from="J1" to="J2" numLanes="2" speed="13.89" priority="3"/>
    <edge id="eb2" from="J2" to="J3" numLanes="2" speed="13.89" priority="3"/>
    <edge id="eb3" from="J3" to="J4" numLanes="2" speed="13.89" priority="3"/>
    <edge id="eb4" from="J4" to="E" numLanes="2" speed="13.89" priority="3"/>
    <edge id="wb0" from="E" to="J4" numLanes="2" speed="13.89" priority="3"/>
    <edge id="wb1" from="J4" to="J3" numLanes="2" speed="13.89" priority="3"/>
    <edge id="wb2" from="J3" to="J2" numLanes="2" speed="13.89" priority="3"/>
    <edge id="wb3" from="J2" to="J1" numLanes="2" speed="13.89" priority="3"/>
    <edge id="wb4" from="J1" to="W" numLanes="2" speed="13.89" priority="3"/>
    <edge id="n1_in" from="N1" to="J1" numLanes="1" speed="8.33" priority="1"/>
    <edge id="n1_out" from="J1" to="N1" numLanes="1" speed="8.33" priority="1"/>
    <edge id="s1_in" from="S1" to="J1" numLanes="1" speed="8.33" priority="1"/>
    <edge id="s1_out" from="J1" to="S1" numLanes="1" speed="8.33" priority="1"/>
    <edge id="n2_in" from="N2" to="J2" numLanes="1" speed="8.33" priority="1"/>
    <edge id="n2_out" from="J2" to="N2" numLanes="1" speed="8.33" priority="1"/>
    <edge id="s2_in" from="S2" to="J2" numLanes="1" speed="8.33" priority="1"/>
    <edge id="s2_out" from="J2" to="S2" numLanes="1" speed="8.33" priority="1"/>
    <edge id="n3_in" from="N3" to="J3" numLanes="1" speed="8.33" priority="1"/>
    <edge id="n3_out" from="J3" to="N3" numLanes="1" speed="8.33" priority="1"/>
    <edge id="s3_in" from="S3" to="J3" numLanes="1" speed="8.33" priority="1"/>
    <edge id="s3_out" from="J3" to="S3" numLanes="1" speed="8.33" priority="1"/>
    <edge id="n4_in" from="N4" to="J4" numLanes="1" speed="8.33" priority="1"/>
    <edge id="n4_out" from="J4" to="N4" numLanes="1" speed="8.33" priority="1"/>
    <edge id="s4_in" from="S4" to="J4" numLanes="1" speed="8.33" priority="1"/>
    <edge id="s4_out" from="J4" to="S4" numLanes="1" speed="8.33" priority="1"/>
</edges>

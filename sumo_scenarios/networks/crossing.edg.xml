<?xml version="1.0" encoding="UTF-8"?>
<!-- Major road (priority 2) and minor road (priority 1), one lane each way, 50 km/h. -->
<edges>
    <edge id="wc" from="W" to="C" priority="2" numLanes="1" speed="13.89"/>
    <edge id="ce" from="C" to="E" priority="2" numLanes="1" speed="13.89"/>
    <edge id="ec" from="E" to="C" priority="2" numLanes="1" speed="13.89"/>
    <edge id="cw" from="C" to="W" priority="2" numLanes="1" speed="13.89"/>
    <edge id="sc" from="S" to="C" priority="1" numLanes="1" speed="13.89"/>
    <edge id="cn" from="C" to="N" priority="1" numLanes="1" speed="13.89"/>
    <edge id="nc" from="N" to="C" priority="1" numLanes="1" speed="13.89"/>
    <edge id="cs" from="C" to="S" priority="1" numLanes="1" speed="13.89"/>
</edges>

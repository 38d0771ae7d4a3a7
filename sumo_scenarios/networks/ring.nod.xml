<?xml version="1.0" encoding="UTF-8"?>
<!-- Single-lane ring road of 230 m circumference (radius 36.606 m), after Sugiyama et al. (2008). -->
<nodes>
    <node id="E" x="36.606" y="0.000" type="priority"/>
    <node id="W" x="-36.606" y="0.000" type="priority"/>
</nodes>

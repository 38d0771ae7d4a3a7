<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-16 13:48:53 by Eclipse SUMO netconvert Version 1.15.0
<configuration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="ring.nod.xml"/>
        <edge-files value="ring.edg.xml"/>
    </input>

    <output>
        <output-file value="ring.net.xml"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

    <report>
        <no-warnings value="true"/>
    </report>

</configuration>
-->

<net version="1.9" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="36.61,36.61" convBoundary="0.00,0.00,73.21,73.21" origBoundary="-36.61,-36.61,36.61,36.61" projParameter="!"/>

    <edge id=":E_0" function="internal">
        <lane id=":E_0_0" index="0" speed="30.00" length="0.21" shape="73.21,36.50 73.21,36.56 73.21,36.61 73.21,36.65 73.21,36.71"/>
    </edge>
    <edge id=":W_0" function="internal">
        <lane id=":W_0_0" index="0" speed="30.00" length="0.21" shape="0.01,36.71 0.00,36.65 0.00,36.61 0.00,36.56 0.01,36.50"/>
    </edge>

    <edge id="north" from="E" to="W" priority="-1" spreadType="center" shape="73.21,36.61 72.90,41.38 71.96,46.08 70.43,50.61 68.31,54.91 65.65,58.89 62.49,62.49 58.89,65.65 54.91,68.31 50.61,70.43 46.08,71.96 41.38,72.90 36.61,73.21 31.83,72.90 27.13,71.96 22.60,70.43 18.30,68.31 14.32,65.65 10.72,62.49 7.57,58.89 4.91,54.91 2.79,50.61 1.25,46.08 0.31,41.38 0.00,36.61">
        <lane id="north_0" index="0" speed="30.00" length="114.71" shape="73.21,36.71 72.90,41.38 71.96,46.08 70.43,50.61 68.31,54.91 65.65,58.89 62.49,62.49 58.89,65.65 54.91,68.31 50.61,70.43 46.08,71.96 41.38,72.90 36.61,73.21 31.83,72.90 27.13,71.96 22.60,70.43 18.30,68.31 14.32,65.65 10.72,62.49 7.57,58.89 4.91,54.91 2.79,50.61 1.25,46.08 0.31,41.38 0.01,36.71"/>
    </edge>
    <edge id="south" from="W" to="E" priority="-1" spreadType="center" shape="0.00,36.61 0.31,31.83 1.25,27.13 2.79,22.60 4.91,18.30 7.57,14.32 10.72,10.72 14.32,7.57 18.30,4.91 22.60,2.79 27.13,1.25 31.83,0.31 36.61,0.00 41.38,0.31 46.08,1.25 50.61,2.79 54.91,4.91 58.89,7.57 62.49,10.72 65.65,14.32 68.31,18.30 70.43,22.60 71.96,27.13 72.90,31.83 73.21,36.61">
        <lane id="south_0" index="0" speed="30.00" length="114.71" shape="0.01,36.50 0.31,31.83 1.25,27.13 2.79,22.60 4.91,18.30 7.57,14.32 10.72,10.72 14.32,7.57 18.30,4.91 22.60,2.79 27.13,1.25 31.83,0.31 36.61,0.00 41.38,0.31 46.08,1.25 50.61,2.79 54.91,4.91 58.89,7.57 62.49,10.72 65.65,14.32 68.31,18.30 70.43,22.60 71.96,27.13 72.90,31.83 73.21,36.50"/>
    </edge>

    <junction id="E" type="priority" x="73.21" y="36.61" incLanes="south_0" intLanes=":E_0_0" shape="74.80,36.40 71.61,36.61 74.80,36.82 74.81,36.66 74.81,36.61 74.81,36.49">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="W" type="priority" x="0.00" y="36.61" incLanes="north_0" intLanes=":W_0_0" shape="-1.59,36.82 1.60,36.61 -1.59,36.40 -1.60,36.55 -1.60,36.61 -1.60,36.73">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>

    <connection from="north" to="south" fromLane="0" toLane="0" via=":W_0_0" dir="s" state="M"/>
    <connection from="south" to="north" fromLane="0" toLane="0" via=":E_0_0" dir="s" state="M"/>

    <connection from=":E_0" to="north" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":W_0" to="south" fromLane="0" toLane="0" dir="s" state="M"/>

</net>

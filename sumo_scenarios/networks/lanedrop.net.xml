<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-16 18:14:29 by Eclipse SUMO netconvert Version 1.15.0
<configuration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="lanedrop.nod.xml"/>
        <edge-files value="lanedrop.edg.xml"/>
        <connection-files value="lanedrop.con.xml"/>
    </input>

    <output>
        <output-file value="lanedrop.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,3000.00,0.00" origBoundary="0.00,0.00,3000.00,0.00" projParameter="!"/>

    <edge id=":drop_0" function="internal">
        <lane id=":drop_0_0" index="0" speed="30.00" length="8.00" shape="1996.00,-4.80 2004.00,-4.80"/>
        <lane id=":drop_0_1" index="1" speed="30.00" length="8.00" shape="1996.00,-1.60 2004.00,-1.60"/>
    </edge>

    <edge id="down" from="drop" to="end" priority="3">
        <lane id="down_0" index="0" speed="30.00" length="996.00" shape="2004.00,-4.80 3000.00,-4.80"/>
        <lane id="down_1" index="1" speed="30.00" length="996.00" shape="2004.00,-1.60 3000.00,-1.60"/>
    </edge>
    <edge id="up" from="start" to="drop" priority="3">
        <lane id="up_0" index="0" speed="30.00" length="1996.00" shape="0.00,-8.00 1996.00,-8.00"/>
        <lane id="up_1" index="1" speed="30.00" length="1996.00" shape="0.00,-4.80 1996.00,-4.80"/>
        <lane id="up_2" index="2" speed="30.00" length="1996.00" shape="0.00,-1.60 1996.00,-1.60"/>
    </edge>

    <junction id="drop" type="priority" x="2000.00" y="0.00" incLanes="up_0 up_1 up_2" intLanes=":drop_0_0 :drop_0_1" shape="2004.00,0.00 2004.00,-6.40 2000.97,-7.23 1999.03,-8.77 1997.79,-9.36 1996.00,-9.60 1996.00,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="end" type="dead_end" x="3000.00" y="0.00" incLanes="down_0 down_1" intLanes="" shape="3000.00,-6.40 3000.00,0.00"/>
    <junction id="start" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-9.60"/>

    <connection from="up" to="down" fromLane="1" toLane="0" via=":drop_0_0" dir="s" state="M"/>
    <connection from="up" to="down" fromLane="2" toLane="1" via=":drop_0_1" dir="s" state="M"/>

    <connection from=":drop_0" to="down" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":drop_0" to="down" fromLane="1" toLane="1" dir="s" state="M"/>

</net>

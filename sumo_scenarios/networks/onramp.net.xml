<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-16 13:48:53 by Eclipse SUMO netconvert Version 1.15.0
<configuration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="onramp.nod.xml"/>
        <edge-files value="onramp.edg.xml"/>
        <connection-files value="onramp.con.xml"/>
    </input>

    <output>
        <output-file value="onramp.net.xml"/>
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

    <location netOffset="0.00,60.00" convBoundary="0.00,0.00,3500.00,60.00" origBoundary="0.00,-60.00,3500.00,0.00" projParameter="!"/>

    <edge id=":drop_0" function="internal">
        <lane id=":drop_0_0" index="0" speed="30.00" length="8.00" shape="1796.00,52.00 1804.00,52.00"/>
        <lane id=":drop_0_1" index="1" speed="30.00" length="8.00" shape="1796.00,55.20 1804.00,55.20"/>
        <lane id=":drop_0_2" index="2" speed="30.00" length="8.00" shape="1796.00,58.40 1804.00,58.40"/>
    </edge>
    <edge id=":merge_0" function="internal">
        <lane id=":merge_0_0" index="0" speed="25.00" length="3.24" shape="1434.52,48.56 1435.47,48.70 1436.12,48.77 1436.78,48.80 1437.74,48.80"/>
    </edge>
    <edge id=":merge_1" function="internal">
        <lane id=":merge_1_0" index="0" speed="30.00" length="3.24" shape="1434.50,52.00 1437.74,52.00"/>
        <lane id=":merge_1_1" index="1" speed="30.00" length="3.24" shape="1434.50,55.20 1437.74,55.20"/>
        <lane id=":merge_1_2" index="2" speed="30.00" length="3.24" shape="1434.50,58.40 1437.74,58.40"/>
    </edge>

    <edge id="acc" from="merge" to="drop" priority="3">
        <lane id="acc_0" index="0" speed="30.00" length="358.26" acceleration="1" shape="1437.74,48.80 1796.00,48.80"/>
        <lane id="acc_1" index="1" speed="30.00" length="358.26" shape="1437.74,52.00 1796.00,52.00"/>
        <lane id="acc_2" index="2" speed="30.00" length="358.26" shape="1437.74,55.20 1796.00,55.20"/>
        <lane id="acc_3" index="3" speed="30.00" length="358.26" shape="1437.74,58.40 1796.00,58.40"/>
    </edge>
    <edge id="down" from="drop" to="end" priority="3">
        <lane id="down_0" index="0" speed="30.00" length="1696.00" shape="1804.00,52.00 3500.00,52.00"/>
        <lane id="down_1" index="1" speed="30.00" length="1696.00" shape="1804.00,55.20 3500.00,55.20"/>
        <lane id="down_2" index="2" speed="30.00" length="1696.00" shape="1804.00,58.40 3500.00,58.40"/>
    </edge>
    <edge id="ramp" from="rampstart" to="merge" priority="1">
        <lane id="ramp_0" index="0" speed="20.00" length="338.02" shape="1100.24,-1.58 1434.52,48.56"/>
    </edge>
    <edge id="up" from="start" to="merge" priority="3">
        <lane id="up_0" index="0" speed="30.00" length="1434.50" shape="0.00,52.00 1434.50,52.00"/>
        <lane id="up_1" index="1" speed="30.00" length="1434.50" shape="0.00,55.20 1434.50,55.20"/>
        <lane id="up_2" index="2" speed="30.00" length="1434.50" shape="0.00,58.40 1434.50,58.40"/>
    </edge>

    <junction id="drop" type="priority" x="1800.00" y="60.00" incLanes="acc_0 acc_1 acc_2 acc_3" intLanes=":drop_0_0 :drop_0_1 :drop_0_2" shape="1804.00,60.00 1804.00,50.40 1800.97,49.57 1799.03,48.03 1797.79,47.44 1796.00,47.20 1796.00,60.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="end" type="dead_end" x="3500.00" y="60.00" incLanes="down_0 down_1 down_2" intLanes="" shape="3500.00,50.40 3500.00,60.00"/>
    <junction id="merge" type="priority" x="1500.00" y="60.00" incLanes="ramp_0 up_0 up_1 up_2" intLanes=":merge_0_0 :merge_1_0 :merge_1_1 :merge_1_2" shape="1437.74,60.00 1437.74,47.20 1436.63,47.19 1436.24,47.17 1435.85,47.13 1435.39,47.07 1434.76,46.98 1434.28,50.14 1434.50,50.40 1434.50,60.00">
        <request index="0" response="0000" foes="0000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="rampstart" type="dead_end" x="1100.00" y="0.00" incLanes="" intLanes="" shape="1100.00,-0.00 1100.47,-3.16"/>
    <junction id="start" type="dead_end" x="0.00" y="60.00" incLanes="" intLanes="" shape="0.00,60.00 0.00,50.40"/>

    <connection from="acc" to="down" fromLane="1" toLane="0" via=":drop_0_0" dir="s" state="M"/>
    <connection from="acc" to="down" fromLane="2" toLane="1" via=":drop_0_1" dir="s" state="M"/>
    <connection from="acc" to="down" fromLane="3" toLane="2" via=":drop_0_2" dir="s" state="M"/>
    <connection from="ramp" to="acc" fromLane="0" toLane="0" via=":merge_0_0" dir="s" state="M"/>
    <connection from="up" to="acc" fromLane="0" toLane="1" via=":merge_1_0" dir="s" state="M"/>
    <connection from="up" to="acc" fromLane="1" toLane="2" via=":merge_1_1" dir="s" state="M"/>
    <connection from="up" to="acc" fromLane="2" toLane="3" via=":merge_1_2" dir="s" state="M"/>

    <connection from=":drop_0" to="down" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":drop_0" to="down" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":drop_0" to="down" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":merge_0" to="acc" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":merge_1" to="acc" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":merge_1" to="acc" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":merge_1" to="acc" fromLane="2" toLane="3" dir="s" state="M"/>

</net>

<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17 05:48:48 by Eclipse SUMO netconvert Version 1.15.0
<configuration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="offramp.nod.xml"/>
        <edge-files value="offramp.edg.xml"/>
        <connection-files value="offramp.con.xml"/>
    </input>

    <output>
        <output-file value="offramp.net.xml"/>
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

    <location netOffset="0.00,150.00" convBoundary="0.00,0.00,3000.00,150.00" origBoundary="0.00,-150.00,3000.00,0.00" projParameter="!"/>

    <edge id=":b_0" function="internal">
        <lane id=":b_0_0" index="0" speed="27.77" length="17.07" shape="1512.49,142.00 1517.94,141.54 1522.05,140.41 1525.45,138.94 1528.78,137.50"/>
    </edge>
    <edge id=":b_1" function="internal">
        <lane id=":b_1_0" index="0" speed="33.33" length="17.11" shape="1512.49,142.00 1529.60,142.00"/>
        <lane id=":b_1_1" index="1" speed="33.33" length="17.11" shape="1512.49,145.20 1529.60,145.20"/>
        <lane id=":b_1_2" index="2" speed="33.33" length="17.11" shape="1512.49,148.40 1529.60,148.40"/>
    </edge>

    <edge id="ab" from="a" to="b" priority="-1">
        <lane id="ab_0" index="0" speed="33.33" length="1512.49" shape="0.00,142.00 1512.49,142.00"/>
        <lane id="ab_1" index="1" speed="33.33" length="1512.49" shape="0.00,145.20 1512.49,145.20"/>
        <lane id="ab_2" index="2" speed="33.33" length="1512.49" shape="0.00,148.40 1512.49,148.40"/>
    </edge>
    <edge id="bc" from="b" to="c" priority="-1">
        <lane id="bc_0" index="0" speed="33.33" length="1470.40" shape="1529.60,142.00 3000.00,142.00"/>
        <lane id="bc_1" index="1" speed="33.33" length="1470.40" shape="1529.60,145.20 3000.00,145.20"/>
        <lane id="bc_2" index="2" speed="33.33" length="1470.40" shape="1529.60,148.40 3000.00,148.40"/>
    </edge>
    <edge id="br" from="b" to="r" priority="-1">
        <lane id="br_0" index="0" speed="22.22" length="395.86" shape="1528.78,137.50 1899.44,-1.50"/>
    </edge>

    <junction id="a" type="dead_end" x="0.00" y="150.00" incLanes="" intLanes="" shape="0.00,150.00 0.00,140.40"/>
    <junction id="b" type="priority" x="1500.00" y="150.00" incLanes="ab_0 ab_1 ab_2" intLanes=":b_0_0 :b_1_0 :b_1_1 :b_1_2" shape="1529.60,150.00 1529.60,140.40 1529.35,139.00 1528.22,136.00 1524.97,137.32 1522.56,138.42 1520.55,139.28 1518.50,139.90 1515.96,140.27 1512.49,140.40 1512.49,150.00">
        <request index="0" response="0000" foes="0000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="c" type="dead_end" x="3000.00" y="150.00" incLanes="bc_0 bc_1 bc_2" intLanes="" shape="3000.00,140.40 3000.00,150.00"/>
    <junction id="r" type="dead_end" x="1900.00" y="0.00" incLanes="br_0" intLanes="" shape="1898.88,-3.00 1900.00,0.00"/>

    <connection from="ab" to="br" fromLane="0" toLane="0" via=":b_0_0" dir="R" state="M"/>
    <connection from="ab" to="bc" fromLane="0" toLane="0" via=":b_1_0" dir="s" state="M"/>
    <connection from="ab" to="bc" fromLane="1" toLane="1" via=":b_1_1" dir="s" state="M"/>
    <connection from="ab" to="bc" fromLane="2" toLane="2" via=":b_1_2" dir="s" state="M"/>

    <connection from=":b_0" to="br" fromLane="0" toLane="0" dir="R" state="M"/>
    <connection from=":b_1" to="bc" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":b_1" to="bc" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":b_1" to="bc" fromLane="2" toLane="2" dir="s" state="M"/>

</net>

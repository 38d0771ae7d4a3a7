<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17 04:07:14 by Eclipse SUMO netconvert Version 1.15.0
<configuration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="speedzone.nod.xml"/>
        <edge-files value="speedzone.edg.xml"/>
    </input>

    <output>
        <output-file value="speedzone.net.xml"/>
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

    <location netOffset="0.00,600.00" convBoundary="0.00,0.00,3000.00,600.00" origBoundary="0.00,-600.00,3000.00,0.00" projParameter="!"/>

    <edge id=":B_0" function="internal">
        <lane id=":B_0_0" index="0" speed="23.34" length="0.10" shape="1500.00,595.20 1500.00,595.20"/>
        <lane id=":B_0_1" index="1" speed="23.34" length="0.10" shape="1500.00,598.40 1500.00,598.40"/>
    </edge>
    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="7.33" length="11.73" shape="2992.80,598.40 2995.25,597.85 2997.00,596.20 2998.05,593.45 2998.40,589.60"/>
    </edge>

    <edge id="ab" from="A" to="B" priority="-1">
        <lane id="ab_0" index="0" speed="30.00" length="1500.00" shape="0.00,595.20 1500.00,595.20"/>
        <lane id="ab_1" index="1" speed="30.00" length="1500.00" shape="0.00,598.40 1500.00,598.40"/>
    </edge>
    <edge id="bc" from="B" to="C" priority="-1">
        <lane id="bc_0" index="0" speed="16.67" length="1492.80" shape="1500.00,595.20 2992.80,595.20"/>
        <lane id="bc_1" index="1" speed="16.67" length="1492.80" shape="1500.00,598.40 2992.80,598.40"/>
    </edge>
    <edge id="cd" from="C" to="D" priority="-1">
        <lane id="cd_0" index="0" speed="16.67" length="589.60" shape="2998.40,589.60 2998.40,0.00"/>
    </edge>

    <junction id="A" type="dead_end" x="0.00" y="600.00" incLanes="" intLanes="" shape="0.00,600.00 0.00,593.60"/>
    <junction id="B" type="priority" x="1500.00" y="600.00" incLanes="ab_0 ab_1" intLanes=":B_0_0 :B_0_1" shape="1500.00,600.00 1500.00,593.60 1500.00,600.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="C" type="priority" x="3000.00" y="600.00" incLanes="bc_0 bc_1" intLanes=":C_0_0" shape="3000.00,589.60 2996.80,589.60 2996.36,591.82 2995.80,592.60 2995.02,593.16 2994.02,593.49 2992.80,593.60 2992.80,600.00 2995.00,599.71 2996.80,598.84 2998.20,597.40 2999.20,595.38 2999.80,592.78">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="D" type="dead_end" x="3000.00" y="0.00" incLanes="cd_0" intLanes="" shape="2996.80,0.00 3000.00,0.00"/>

    <connection from="ab" to="bc" fromLane="0" toLane="0" via=":B_0_0" dir="s" state="M"/>
    <connection from="ab" to="bc" fromLane="1" toLane="1" via=":B_0_1" dir="s" state="M"/>
    <connection from="bc" to="cd" fromLane="1" toLane="0" via=":C_0_0" dir="r" state="M"/>

    <connection from=":B_0" to="bc" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_0" to="bc" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_0" to="cd" fromLane="0" toLane="0" dir="r" state="M"/>

</net>

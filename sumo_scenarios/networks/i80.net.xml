<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-16 13:48:52 by Eclipse SUMO netconvert Version 1.15.0
<configuration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="i80.nod.xml"/>
        <edge-files value="i80.edg.xml"/>
    </input>

    <output>
        <output-file value="i80.net.xml"/>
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

    <location netOffset="0.00,100.00" convBoundary="0.00,0.00,3000.00,100.00" origBoundary="0.00,-100.00,3000.00,0.00" projParameter="!"/>

    <edge id="hw" from="A0" to="A1" priority="-1">
        <lane id="hw_0" index="0" speed="30.00" length="3000.00" width="3.70" shape="0.00,79.65 3000.00,79.65"/>
        <lane id="hw_1" index="1" speed="30.00" length="3000.00" width="3.70" shape="0.00,83.35 3000.00,83.35"/>
        <lane id="hw_2" index="2" speed="30.00" length="3000.00" width="3.70" shape="0.00,87.05 3000.00,87.05"/>
        <lane id="hw_3" index="3" speed="30.00" length="3000.00" width="3.70" shape="0.00,90.75 3000.00,90.75"/>
        <lane id="hw_4" index="4" speed="30.00" length="3000.00" width="3.70" shape="0.00,94.45 3000.00,94.45"/>
        <lane id="hw_5" index="5" speed="30.00" length="3000.00" width="3.70" shape="0.00,98.15 3000.00,98.15"/>
    </edge>
    <edge id="hw_idm" from="B0" to="B1" priority="-1">
        <lane id="hw_idm_0" index="0" speed="30.00" length="3000.00" width="3.70" shape="0.00,-20.35 3000.00,-20.35"/>
        <lane id="hw_idm_1" index="1" speed="30.00" length="3000.00" width="3.70" shape="0.00,-16.65 3000.00,-16.65"/>
        <lane id="hw_idm_2" index="2" speed="30.00" length="3000.00" width="3.70" shape="0.00,-12.95 3000.00,-12.95"/>
        <lane id="hw_idm_3" index="3" speed="30.00" length="3000.00" width="3.70" shape="0.00,-9.25 3000.00,-9.25"/>
        <lane id="hw_idm_4" index="4" speed="30.00" length="3000.00" width="3.70" shape="0.00,-5.55 3000.00,-5.55"/>
        <lane id="hw_idm_5" index="5" speed="30.00" length="3000.00" width="3.70" shape="0.00,-1.85 3000.00,-1.85"/>
    </edge>

    <junction id="A0" type="dead_end" x="0.00" y="100.00" incLanes="" intLanes="" shape="0.00,100.00 0.00,77.80"/>
    <junction id="A1" type="dead_end" x="3000.00" y="100.00" incLanes="hw_0 hw_1 hw_2 hw_3 hw_4 hw_5" intLanes="" shape="3000.00,77.80 3000.00,100.00"/>
    <junction id="B0" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-22.20"/>
    <junction id="B1" type="dead_end" x="3000.00" y="0.00" incLanes="hw_idm_0 hw_idm_1 hw_idm_2 hw_idm_3 hw_idm_4 hw_idm_5" intLanes="" shape="3000.00,-22.20 3000.00,0.00"/>

</net>

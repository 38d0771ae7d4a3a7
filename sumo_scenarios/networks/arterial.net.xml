<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-16 18:15:10 by Eclipse SUMO netconvert Version 1.15.0
<configuration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="arterial.nod.xml"/>
        <edge-files value="arterial.edg.xml"/>
    </input>

    <output>
        <output-file value="arterial.net.xml"/>
    </output>

    <tls_building>
        <tls.cycle.time value="60"/>
    </tls_building>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

    <report>
        <no-warnings value="true"/>
    </report>

</configuration>
-->

<net version="1.9" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,200.00" convBoundary="0.00,0.00,2000.00,400.00" origBoundary="0.00,-200.00,2000.00,200.00" projParameter="!"/>

    <edge id=":J1_0" function="internal">
        <lane id=":J1_0_0" index="0" speed="6.51" length="9.03" shape="398.40,210.40 398.05,207.95 397.00,206.20 395.25,205.15 392.80,204.80"/>
    </edge>
    <edge id=":J1_1" function="internal">
        <lane id=":J1_1_0" index="0" speed="8.33" length="20.80" shape="398.40,210.40 398.40,189.60"/>
    </edge>
    <edge id=":J1_2" function="internal">
        <lane id=":J1_2_0" index="0" speed="8.67" length="5.56" shape="398.40,210.40 398.95,205.15 399.06,204.89"/>
    </edge>
    <edge id=":J1_14" function="internal">
        <lane id=":J1_14_0" index="0" speed="8.67" length="11.29" shape="399.06,204.89 400.60,201.40 403.35,199.15 407.20,198.40"/>
    </edge>
    <edge id=":J1_3" function="internal">
        <lane id=":J1_3_0" index="0" speed="6.51" length="9.03" shape="407.20,204.80 404.75,205.15 403.00,206.20 401.95,207.95 401.60,210.40"/>
    </edge>
    <edge id=":J1_4" function="internal">
        <lane id=":J1_4_0" index="0" speed="13.89" length="14.40" shape="407.20,204.80 392.80,204.80"/>
        <lane id=":J1_4_1" index="1" speed="13.89" length="14.40" shape="407.20,201.60 392.80,201.60"/>
    </edge>
    <edge id=":J1_6" function="internal">
        <lane id=":J1_6_0" index="0" speed="8.67" length="3.71" shape="407.20,201.60 403.56,200.89"/>
    </edge>
    <edge id=":J1_15" function="internal">
        <lane id=":J1_15_0" index="0" speed="8.67" length="13.14" shape="403.56,200.89 403.35,200.85 400.60,198.60 398.95,194.85 398.40,189.60"/>
    </edge>
    <edge id=":J1_7" function="internal">
        <lane id=":J1_7_0" index="0" speed="6.51" length="9.03" shape="401.60,189.60 401.95,192.05 403.00,193.80 404.75,194.85 407.20,195.20"/>
    </edge>
    <edge id=":J1_8" function="internal">
        <lane id=":J1_8_0" index="0" speed="8.33" length="20.80" shape="401.60,189.60 401.60,210.40"/>
    </edge>
    <edge id=":J1_9" function="internal">
        <lane id=":J1_9_0" index="0" speed="8.67" length="5.56" shape="401.60,189.60 401.05,194.85 400.94,195.11"/>
    </edge>
    <edge id=":J1_16" function="internal">
        <lane id=":J1_16_0" index="0" speed="8.67" length="11.29" shape="400.94,195.11 399.40,198.60 396.65,200.85 392.80,201.60"/>
    </edge>
    <edge id=":J1_10" function="internal">
        <lane id=":J1_10_0" index="0" speed="6.51" length="9.03" shape="392.80,195.20 395.25,194.85 397.00,193.80 398.05,192.05 398.40,189.60"/>
    </edge>
    <edge id=":J1_11" function="internal">
        <lane id=":J1_11_0" index="0" speed="13.89" length="14.40" shape="392.80,195.20 407.20,195.20"/>
        <lane id=":J1_11_1" index="1" speed="13.89" length="14.40" shape="392.80,198.40 407.20,198.40"/>
    </edge>
    <edge id=":J1_13" function="internal">
        <lane id=":J1_13_0" index="0" speed="8.67" length="3.71" shape="392.80,198.40 396.44,199.11"/>
    </edge>
    <edge id=":J1_17" function="internal">
        <lane id=":J1_17_0" index="0" speed="8.67" length="13.14" shape="396.44,199.11 396.65,199.15 399.40,201.40 401.05,205.15 401.60,210.40"/>
    </edge>
    <edge id=":J2_0" function="internal">
        <lane id=":J2_0_0" index="0" speed="6.51" length="9.03" shape="798.40,210.40 798.05,207.95 797.00,206.20 795.25,205.15 792.80,204.80"/>
    </edge>
    <edge id=":J2_1" function="internal">
        <lane id=":J2_1_0" index="0" speed="8.33" length="20.80" shape="798.40,210.40 798.40,189.60"/>
    </edge>
    <edge id=":J2_2" function="internal">
        <lane id=":J2_2_0" index="0" speed="8.67" length="5.56" shape="798.40,210.40 798.95,205.15 799.06,204.89"/>
    </edge>
    <edge id=":J2_14" function="internal">
        <lane id=":J2_14_0" index="0" speed="8.67" length="11.29" shape="799.06,204.89 800.60,201.40 803.35,199.15 807.20,198.40"/>
    </edge>
    <edge id=":J2_3" function="internal">
        <lane id=":J2_3_0" index="0" speed="6.51" length="9.03" shape="807.20,204.80 804.75,205.15 803.00,206.20 801.95,207.95 801.60,210.40"/>
    </edge>
    <edge id=":J2_4" function="internal">
        <lane id=":J2_4_0" index="0" speed="13.89" length="14.40" shape="807.20,204.80 792.80,204.80"/>
        <lane id=":J2_4_1" index="1" speed="13.89" length="14.40" shape="807.20,201.60 792.80,201.60"/>
    </edge>
    <edge id=":J2_6" function="internal">
        <lane id=":J2_6_0" index="0" speed="8.67" length="3.71" shape="807.20,201.60 803.56,200.89"/>
    </edge>
    <edge id=":J2_15" function="internal">
        <lane id=":J2_15_0" index="0" speed="8.67" length="13.14" shape="803.56,200.89 803.35,200.85 800.60,198.60 798.95,194.85 798.40,189.60"/>
    </edge>
    <edge id=":J2_7" function="internal">
        <lane id=":J2_7_0" index="0" speed="6.51" length="9.03" shape="801.60,189.60 801.95,192.05 803.00,193.80 804.75,194.85 807.20,195.20"/>
    </edge>
    <edge id=":J2_8" function="internal">
        <lane id=":J2_8_0" index="0" speed="8.33" length="20.80" shape="801.60,189.60 801.60,210.40"/>
    </edge>
    <edge id=":J2_9" function="internal">
        <lane id=":J2_9_0" index="0" speed="8.67" length="5.56" shape="801.60,189.60 801.05,194.85 800.94,195.11"/>
    </edge>
    <edge id=":J2_16" function="internal">
        <lane id=":J2_16_0" index="0" speed="8.67" length="11.29" shape="800.94,195.11 799.40,198.60 796.65,200.85 792.80,201.60"/>
    </edge>
    <edge id=":J2_10" function="internal">
        <lane id=":J2_10_0" index="0" speed="6.51" length="9.03" shape="792.80,195.20 795.25,194.85 797.00,193.80 798.05,192.05 798.40,189.60"/>
    </edge>
    <edge id=":J2_11" function="internal">
        <lane id=":J2_11_0" index="0" speed="13.89" length="14.40" shape="792.80,195.20 807.20,195.20"/>
        <lane id=":J2_11_1" index="1" speed="13.89" length="14.40" shape="792.80,198.40 807.20,198.40"/>
    </edge>
    <edge id=":J2_13" function="internal">
        <lane id=":J2_13_0" index="0" speed="8.67" length="3.71" shape="792.80,198.40 796.44,199.11"/>
    </edge>
    <edge id=":J2_17" function="internal">
        <lane id=":J2_17_0" index="0" speed="8.67" length="13.14" shape="796.44,199.11 796.65,199.15 799.40,201.40 801.05,205.15 801.60,210.40"/>
    </edge>
    <edge id=":J3_0" function="internal">
        <lane id=":J3_0_0" index="0" speed="6.51" length="9.03" shape="1198.40,210.40 1198.05,207.95 1197.00,206.20 1195.25,205.15 1192.80,204.80"/>
    </edge>
    <edge id=":J3_1" function="internal">
        <lane id=":J3_1_0" index="0" speed="8.33" length="20.80" shape="1198.40,210.40 1198.40,189.60"/>
    </edge>
    <edge id=":J3_2" function="internal">
        <lane id=":J3_2_0" index="0" speed="8.67" length="5.56" shape="1198.40,210.40 1198.95,205.15 1199.06,204.89"/>
    </edge>
    <edge id=":J3_14" function="internal">
        <lane id=":J3_14_0" index="0" speed="8.67" length="11.29" shape="1199.06,204.89 1200.60,201.40 1203.35,199.15 1207.20,198.40"/>
    </edge>
    <edge id=":J3_3" function="internal">
        <lane id=":J3_3_0" index="0" speed="6.51" length="9.03" shape="1207.20,204.80 1204.75,205.15 1203.00,206.20 1201.95,207.95 1201.60,210.40"/>
    </edge>
    <edge id=":J3_4" function="internal">
        <lane id=":J3_4_0" index="0" speed="13.89" length="14.40" shape="1207.20,204.80 1192.80,204.80"/>
        <lane id=":J3_4_1" index="1" speed="13.89" length="14.40" shape="1207.20,201.60 1192.80,201.60"/>
    </edge>
    <edge id=":J3_6" function="internal">
        <lane id=":J3_6_0" index="0" speed="8.67" length="3.71" shape="1207.20,201.60 1203.56,200.89"/>
    </edge>
    <edge id=":J3_15" function="internal">
        <lane id=":J3_15_0" index="0" speed="8.67" length="13.14" shape="1203.56,200.89 1203.35,200.85 1200.60,198.60 1198.95,194.85 1198.40,189.60"/>
    </edge>
    <edge id=":J3_7" function="internal">
        <lane id=":J3_7_0" index="0" speed="6.51" length="9.03" shape="1201.60,189.60 1201.95,192.05 1203.00,193.80 1204.75,194.85 1207.20,195.20"/>
    </edge>
    <edge id=":J3_8" function="internal">
        <lane id=":J3_8_0" index="0" speed="8.33" length="20.80" shape="1201.60,189.60 1201.60,210.40"/>
    </edge>
    <edge id=":J3_9" function="internal">
        <lane id=":J3_9_0" index="0" speed="8.67" length="5.56" shape="1201.60,189.60 1201.05,194.85 1200.94,195.11"/>
    </edge>
    <edge id=":J3_16" function="internal">
        <lane id=":J3_16_0" index="0" speed="8.67" length="11.29" shape="1200.94,195.11 1199.40,198.60 1196.65,200.85 1192.80,201.60"/>
    </edge>
    <edge id=":J3_10" function="internal">
        <lane id=":J3_10_0" index="0" speed="6.51" length="9.03" shape="1192.80,195.20 1195.25,194.85 1197.00,193.80 1198.05,192.05 1198.40,189.60"/>
    </edge>
    <edge id=":J3_11" function="internal">
        <lane id=":J3_11_0" index="0" speed="13.89" length="14.40" shape="1192.80,195.20 1207.20,195.20"/>
        <lane id=":J3_11_1" index="1" speed="13.89" length="14.40" shape="1192.80,198.40 1207.20,198.40"/>
    </edge>
    <edge id=":J3_13" function="internal">
        <lane id=":J3_13_0" index="0" speed="8.67" length="3.71" shape="1192.80,198.40 1196.44,199.11"/>
    </edge>
    <edge id=":J3_17" function="internal">
        <lane id=":J3_17_0" index="0" speed="8.67" length="13.14" shape="1196.44,199.11 1196.65,199.15 1199.40,201.40 1201.05,205.15 1201.60,210.40"/>
    </edge>
    <edge id=":J4_0" function="internal">
        <lane id=":J4_0_0" index="0" speed="6.51" length="9.03" shape="1598.40,210.40 1598.05,207.95 1597.00,206.20 1595.25,205.15 1592.80,204.80"/>
    </edge>
    <edge id=":J4_1" function="internal">
        <lane id=":J4_1_0" index="0" speed="8.33" length="20.80" shape="1598.40,210.40 1598.40,189.60"/>
    </edge>
    <edge id=":J4_2" function="internal">
        <lane id=":J4_2_0" index="0" speed="8.67" length="5.56" shape="1598.40,210.40 1598.95,205.15 1599.06,204.89"/>
    </edge>
    <edge id=":J4_14" function="internal">
        <lane id=":J4_14_0" index="0" speed="8.67" length="11.29" shape="1599.06,204.89 1600.60,201.40 1603.35,199.15 1607.20,198.40"/>
    </edge>
    <edge id=":J4_3" function="internal">
        <lane id=":J4_3_0" index="0" speed="6.51" length="9.03" shape="1607.20,204.80 1604.75,205.15 1603.00,206.20 1601.95,207.95 1601.60,210.40"/>
    </edge>
    <edge id=":J4_4" function="internal">
        <lane id=":J4_4_0" index="0" speed="13.89" length="14.40" shape="1607.20,204.80 1592.80,204.80"/>
        <lane id=":J4_4_1" index="1" speed="13.89" length="14.40" shape="1607.20,201.60 1592.80,201.60"/>
    </edge>
    <edge id=":J4_6" function="internal">
        <lane id=":J4_6_0" index="0" speed="8.67" length="3.71" shape="1607.20,201.60 1603.56,200.89"/>
    </edge>
    <edge id=":J4_15" function="internal">
        <lane id=":J4_15_0" index="0" speed="8.67" length="13.14" shape="1603.56,200.89 1603.35,200.85 1600.60,198.60 1598.95,194.85 1598.40,189.60"/>
    </edge>
    <edge id=":J4_7" function="internal">
        <lane id=":J4_7_0" index="0" speed="6.51" length="9.03" shape="1601.60,189.60 1601.95,192.05 1603.00,193.80 1604.75,194.85 1607.20,195.20"/>
    </edge>
    <edge id=":J4_8" function="internal">
        <lane id=":J4_8_0" index="0" speed="8.33" length="20.80" shape="1601.60,189.60 1601.60,210.40"/>
    </edge>
    <edge id=":J4_9" function="internal">
        <lane id=":J4_9_0" index="0" speed="8.67" length="5.56" shape="1601.60,189.60 1601.05,194.85 1600.94,195.11"/>
    </edge>
    <edge id=":J4_16" function="internal">
        <lane id=":J4_16_0" index="0" speed="8.67" length="11.29" shape="1600.94,195.11 1599.40,198.60 1596.65,200.85 1592.80,201.60"/>
    </edge>
    <edge id=":J4_10" function="internal">
        <lane id=":J4_10_0" index="0" speed="6.51" length="9.03" shape="1592.80,195.20 1595.25,194.85 1597.00,193.80 1598.05,192.05 1598.40,189.60"/>
    </edge>
    <edge id=":J4_11" function="internal">
        <lane id=":J4_11_0" index="0" speed="13.89" length="14.40" shape="1592.80,195.20 1607.20,195.20"/>
        <lane id=":J4_11_1" index="1" speed="13.89" length="14.40" shape="1592.80,198.40 1607.20,198.40"/>
    </edge>
    <edge id=":J4_13" function="internal">
        <lane id=":J4_13_0" index="0" speed="8.67" length="3.71" shape="1592.80,198.40 1596.44,199.11"/>
    </edge>
    <edge id=":J4_17" function="internal">
        <lane id=":J4_17_0" index="0" speed="8.67" length="13.14" shape="1596.44,199.11 1596.65,199.15 1599.40,201.40 1601.05,205.15 1601.60,210.40"/>
    </edge>

    <edge id="eb0" from="W" to="J1" priority="3">
        <lane id="eb0_0" index="0" speed="13.89" length="392.80" shape="0.00,195.20 392.80,195.20"/>
        <lane id="eb0_1" index="1" speed="13.89" length="392.80" shape="0.00,198.40 392.80,198.40"/>
    </edge>
    <edge id="eb1" from="J1" to="J2" priority="3">
        <lane id="eb1_0" index="0" speed="13.89" length="385.60" shape="407.20,195.20 792.80,195.20"/>
        <lane id="eb1_1" index="1" speed="13.89" length="385.60" shape="407.20,198.40 792.80,198.40"/>
    </edge>
    <edge id="eb2" from="J2" to="J3" priority="3">
        <lane id="eb2_0" index="0" speed="13.89" length="385.60" shape="807.20,195.20 1192.80,195.20"/>
        <lane id="eb2_1" index="1" speed="13.89" length="385.60" shape="807.20,198.40 1192.80,198.40"/>
    </edge>
    <edge id="eb3" from="J3" to="J4" priority="3">
        <lane id="eb3_0" index="0" speed="13.89" length="385.60" shape="1207.20,195.20 1592.80,195.20"/>
        <lane id="eb3_1" index="1" speed="13.89" length="385.60" shape="1207.20,198.40 1592.80,198.40"/>
    </edge>
    <edge id="eb4" from="J4" to="E" priority="3">
        <lane id="eb4_0" index="0" speed="13.89" length="392.80" shape="1607.20,195.20 2000.00,195.20"/>
        <lane id="eb4_1" index="1" speed="13.89" length="392.80" shape="1607.20,198.40 2000.00,198.40"/>
    </edge>
    <edge id="n1_in" from="N1" to="J1" priority="1">
        <lane id="n1_in_0" index="0" speed="8.33" length="189.60" shape="398.40,400.00 398.40,210.40"/>
    </edge>
    <edge id="n1_out" from="J1" to="N1" priority="1">
        <lane id="n1_out_0" index="0" speed="8.33" length="189.60" shape="401.60,210.40 401.60,400.00"/>
    </edge>
    <edge id="n2_in" from="N2" to="J2" priority="1">
        <lane id="n2_in_0" index="0" speed="8.33" length="189.60" shape="798.40,400.00 798.40,210.40"/>
    </edge>
    <edge id="n2_out" from="J2" to="N2" priority="1">
        <lane id="n2_out_0" index="0" speed="8.33" length="189.60" shape="801.60,210.40 801.60,400.00"/>
    </edge>
    <edge id="n3_in" from="N3" to="J3" priority="1">
        <lane id="n3_in_0" index="0" speed="8.33" length="189.60" shape="1198.40,400.00 1198.40,210.40"/>
    </edge>
    <edge id="n3_out" from="J3" to="N3" priority="1">
        <lane id="n3_out_0" index="0" speed="8.33" length="189.60" shape="1201.60,210.40 1201.60,400.00"/>
    </edge>
    <edge id="n4_in" from="N4" to="J4" priority="1">
        <lane id="n4_in_0" index="0" speed="8.33" length="189.60" shape="1598.40,400.00 1598.40,210.40"/>
    </edge>
    <edge id="n4_out" from="J4" to="N4" priority="1">
        <lane id="n4_out_0" index="0" speed="8.33" length="189.60" shape="1601.60,210.40 1601.60,400.00"/>
    </edge>
    <edge id="s1_in" from="S1" to="J1" priority="1">
        <lane id="s1_in_0" index="0" speed="8.33" length="189.60" shape="401.60,0.00 401.60,189.60"/>
    </edge>
    <edge id="s1_out" from="J1" to="S1" priority="1">
        <lane id="s1_out_0" index="0" speed="8.33" length="189.60" shape="398.40,189.60 398.40,0.00"/>
    </edge>
    <edge id="s2_in" from="S2" to="J2" priority="1">
        <lane id="s2_in_0" index="0" speed="8.33" length="189.60" shape="801.60,0.00 801.60,189.60"/>
    </edge>
    <edge id="s2_out" from="J2" to="S2" priority="1">
        <lane id="s2_out_0" index="0" speed="8.33" length="189.60" shape="798.40,189.60 798.40,0.00"/>
    </edge>
    <edge id="s3_in" from="S3" to="J3" priority="1">
        <lane id="s3_in_0" index="0" speed="8.33" length="189.60" shape="1201.60,0.00 1201.60,189.60"/>
    </edge>
    <edge id="s3_out" from="J3" to="S3" priority="1">
        <lane id="s3_out_0" index="0" speed="8.33" length="189.60" shape="1198.40,189.60 1198.40,0.00"/>
    </edge>
    <edge id="s4_in" from="S4" to="J4" priority="1">
        <lane id="s4_in_0" index="0" speed="8.33" length="189.60" shape="1601.60,0.00 1601.60,189.60"/>
    </edge>
    <edge id="s4_out" from="J4" to="S4" priority="1">
        <lane id="s4_out_0" index="0" speed="8.33" length="189.60" shape="1598.40,189.60 1598.40,0.00"/>
    </edge>
    <edge id="wb0" from="E" to="J4" priority="3">
        <lane id="wb0_0" index="0" speed="13.89" length="392.80" shape="2000.00,204.80 1607.20,204.80"/>
        <lane id="wb0_1" index="1" speed="13.89" length="392.80" shape="2000.00,201.60 1607.20,201.60"/>
    </edge>
    <edge id="wb1" from="J4" to="J3" priority="3">
        <lane id="wb1_0" index="0" speed="13.89" length="385.60" shape="1592.80,204.80 1207.20,204.80"/>
        <lane id="wb1_1" index="1" speed="13.89" length="385.60" shape="1592.80,201.60 1207.20,201.60"/>
    </edge>
    <edge id="wb2" from="J3" to="J2" priority="3">
        <lane id="wb2_0" index="0" speed="13.89" length="385.60" shape="1192.80,204.80 807.20,204.80"/>
        <lane id="wb2_1" index="1" speed="13.89" length="385.60" shape="1192.80,201.60 807.20,201.60"/>
    </edge>
    <edge id="wb3" from="J2" to="J1" priority="3">
        <lane id="wb3_0" index="0" speed="13.89" length="385.60" shape="792.80,204.80 407.20,204.80"/>
        <lane id="wb3_1" index="1" speed="13.89" length="385.60" shape="792.80,201.60 407.20,201.60"/>
    </edge>
    <edge id="wb4" from="J1" to="W" priority="3">
        <lane id="wb4_0" index="0" speed="13.89" length="392.80" shape="392.80,204.80 0.00,204.80"/>
        <lane id="wb4_1" index="1" speed="13.89" length="392.80" shape="392.80,201.60 0.00,201.60"/>
    </edge>

    <tlLogic id="J1" type="static" programID="0" offset="0">
        <phase duration="27" state="rrrGGGgrrrGGGg"/>
        <phase duration="3"  state="rrryyyyrrryyyy"/>
        <phase duration="27" state="GGgrrrrGGgrrrr"/>
        <phase duration="3"  state="yyyrrrryyyrrrr"/>
    </tlLogic>
    <tlLogic id="J2" type="static" programID="0" offset="0">
        <phase duration="27" state="rrrGGGgrrrGGGg"/>
        <phase duration="3"  state="rrryyyyrrryyyy"/>
        <phase duration="27" state="GGgrrrrGGgrrrr"/>
        <phase duration="3"  state="yyyrrrryyyrrrr"/>
    </tlLogic>
    <tlLogic id="J3" type="static" programID="0" offset="0">
        <phase duration="27" state="rrrGGGgrrrGGGg"/>
        <phase duration="3"  state="rrryyyyrrryyyy"/>
        <phase duration="27" state="GGgrrrrGGgrrrr"/>
        <phase duration="3"  state="yyyrrrryyyrrrr"/>
    </tlLogic>
    <tlLogic id="J4" type="static" programID="0" offset="0">
        <phase duration="27" state="rrrGGGgrrrGGGg"/>
        <phase duration="3"  state="rrryyyyrrryyyy"/>
        <phase duration="27" state="GGgrrrrGGgrrrr"/>
        <phase duration="3"  state="yyyrrrryyyrrrr"/>
    </tlLogic>

    <junction id="E" type="dead_end" x="2000.00" y="200.00" incLanes="eb4_0 eb4_1" intLanes="" shape="2000.00,200.00 2000.00,193.60 2000.00,200.00"/>
    <junction id="J1" type="traffic_light" x="400.00" y="200.00" incLanes="n1_in_0 wb3_0 wb3_1 s1_in_0 eb0_0 eb0_1" intLanes=":J1_0_0 :J1_1_0 :J1_14_0 :J1_3_0 :J1_4_0 :J1_4_1 :J1_15_0 :J1_7_0 :J1_8_0 :J1_16_0 :J1_10_0 :J1_11_0 :J1_11_1 :J1_17_0" shape="396.80,210.40 403.20,210.40 403.64,208.18 404.20,207.40 404.98,206.84 405.98,206.51 407.20,206.40 407.20,193.60 404.98,193.16 404.20,192.60 403.64,191.82 403.31,190.82 403.20,189.60 396.80,189.60 396.36,191.82 395.80,192.60 395.02,193.16 394.02,193.49 392.80,193.60 392.80,206.40 395.02,206.84 395.80,207.40 396.36,208.18 396.69,209.18">
        <request index="0"  response="00000000110000" foes="00000000110000" cont="0"/>
        <request index="1"  response="11110001110000" foes="11111001110000" cont="0"/>
        <request index="2"  response="11100101110000" foes="11100101110000" cont="1"/>
        <request index="3"  response="00000000000000" foes="10000100000000" cont="0"/>
        <request index="4"  response="00001000000100" foes="10001100000111" cont="0"/>
        <request index="5"  response="00001000000100" foes="10001100000111" cont="0"/>
        <request index="6"  response="01111000000100" foes="01111100000110" cont="1"/>
        <request index="7"  response="01100000000000" foes="01100000000000" cont="0"/>
        <request index="8"  response="11100001111000" foes="11100001111100" cont="0"/>
        <request index="9"  response="11100001110010" foes="11100001110010" cont="1"/>
        <request index="10" response="00000000000000" foes="00000001000010" cont="0"/>
        <request index="11" response="00001000000100" foes="00001111000110" cont="0"/>
        <request index="12" response="00001000000100" foes="00001111000110" cont="0"/>
        <request index="13" response="00001000111100" foes="00001100111110" cont="1"/>
    </junction>
    <junction id="J2" type="traffic_light" x="800.00" y="200.00" incLanes="n2_in_0 wb2_0 wb2_1 s2_in_0 eb1_0 eb1_1" intLanes=":J2_0_0 :J2_1_0 :J2_14_0 :J2_3_0 :J2_4_0 :J2_4_1 :J2_15_0 :J2_7_0 :J2_8_0 :J2_16_0 :J2_10_0 :J2_11_0 :J2_11_1 :J2_17_0" shape="796.80,210.40 803.20,210.40 803.64,208.18 804.20,207.40 804.98,206.84 805.98,206.51 807.20,206.40 807.20,193.60 804.98,193.16 804.20,192.60 803.64,191.82 803.31,190.82 803.20,189.60 796.80,189.60 796.36,191.82 795.80,192.60 795.02,193.16 794.02,193.49 792.80,193.60 792.80,206.40 795.02,206.84 795.80,207.40 796.36,208.18 796.69,209.18">
        <request index="0"  response="00000000110000" foes="00000000110000" cont="0"/>
        <request index="1"  response="11110001110000" foes="11111001110000" cont="0"/>
        <request index="2"  response="11100101110000" foes="11100101110000" cont="1"/>
        <request index="3"  response="00000000000000" foes="10000100000000" cont="0"/>
        <request index="4"  response="00001000000100" foes="10001100000111" cont="0"/>
        <request index="5"  response="00001000000100" foes="10001100000111" cont="0"/>
        <request index="6"  response="01111000000100" foes="01111100000110" cont="1"/>
        <request index="7"  response="01100000000000" foes="01100000000000" cont="0"/>
        <request index="8"  response="11100001111000" foes="11100001111100" cont="0"/>
        <request index="9"  response="11100001110010" foes="11100001110010" cont="1"/>
        <request index="10" response="00000000000000" foes="00000001000010" cont="0"/>
        <request index="11" response="00001000000100" foes="00001111000110" cont="0"/>
        <request index="12" response="00001000000100" foes="00001111000110" cont="0"/>
        <request index="13" response="00001000111100" foes="00001100111110" cont="1"/>
    </junction>
    <junction id="J3" type="traffic_light" x="1200.00" y="200.00" incLanes="n3_in_0 wb1_0 wb1_1 s3_in_0 eb2_0 eb2_1" intLanes=":J3_0_0 :J3_1_0 :J3_14_0 :J3_3_0 :J3_4_0 :J3_4_1 :J3_15_0 :J3_7_0 :J3_8_0 :J3_16_0 :J3_10_0 :J3_11_0 :J3_11_1 :J3_17_0" shape="1196.80,210.40 1203.20,210.40 1203.64,208.18 1204.20,207.40 1204.98,206.84 1205.98,206.51 1207.20,206.40 1207.20,193.60 1204.98,193.16 1204.20,192.60 1203.64,191.82 1203.31,190.82 1203.20,189.60 1196.80,189.60 1196.36,191.82 1195.80,192.60 1195.02,193.16 1194.02,193.49 1192.80,193.60 1192.80,206.40 1195.02,206.84 1195.80,207.40 1196.36,208.18 1196.69,209.18">
        <request index="0"  response="00000000110000" foes="00000000110000" cont="0"/>
        <request index="1"  response="11110001110000" foes="11111001110000" cont="0"/>
        <request index="2"  response="11100101110000" foes="11100101110000" cont="1"/>
        <request index="3"  response="00000000000000" foes="10000100000000" cont="0"/>
        <request index="4"  response="00001000000100" foes="10001100000111" cont="0"/>
        <request index="5"  response="00001000000100" foes="10001100000111" cont="0"/>
        <request index="6"  response="01111000000100" foes="01111100000110" cont="1"/>
        <request index="7"  response="01100000000000" foes="01100000000000" cont="0"/>
        <request index="8"  response="11100001111000" foes="11100001111100" cont="0"/>
        <request index="9"  response="11100001110010" foes="11100001110010" cont="1"/>
        <request index="10" response="00000000000000" foes="00000001000010" cont="0"/>
        <request index="11" response="00001000000100" foes="00001111000110" cont="0"/>
        <request index="12" response="00001000000100" foes="00001111000110" cont="0"/>
        <request index="13" response="00001000111100" foes="00001100111110" cont="1"/>
    </junction>
    <junction id="J4" type="traffic_light" x="1600.00" y="200.00" incLanes="n4_in_0 wb0_0 wb0_1 s4_in_0 eb3_0 eb3_1" intLanes=":J4_0_0 :J4_1_0 :J4_14_0 :J4_3_0 :J4_4_0 :J4_4_1 :J4_15_0 :J4_7_0 :J4_8_0 :J4_16_0 :J4_10_0 :J4_11_0 :J4_11_1 :J4_17_0" shape="1596.80,210.40 1603.20,210.40 1603.64,208.18 1604.20,207.40 1604.98,206.84 1605.98,206.51 1607.20,206.40 1607.20,193.60 1604.98,193.16 1604.20,192.60 1603.64,191.82 1603.31,190.82 1603.20,189.60 1596.80,189.60 1596.36,191.82 1595.80,192.60 1595.02,193.16 1594.02,193.49 1592.80,193.60 1592.80,206.40 1595.02,206.84 1595.80,207.40 1596.36,208.18 1596.69,209.18">
        <request index="0"  response="00000000110000" foes="00000000110000" cont="0"/>
        <request index="1"  response="11110001110000" foes="11111001110000" cont="0"/>
        <request index="2"  response="11100101110000" foes="11100101110000" cont="1"/>
        <request index="3"  response="00000000000000" foes="10000100000000" cont="0"/>
        <request index="4"  response="00001000000100" foes="10001100000111" cont="0"/>
        <request index="5"  response="00001000000100" foes="10001100000111" cont="0"/>
        <request index="6"  response="01111000000100" foes="01111100000110" cont="1"/>
        <request index="7"  response="01100000000000" foes="01100000000000" cont="0"/>
        <request index="8"  response="11100001111000" foes="11100001111100" cont="0"/>
        <request index="9"  response="11100001110010" foes="11100001110010" cont="1"/>
        <request index="10" response="00000000000000" foes="00000001000010" cont="0"/>
        <request index="11" response="00001000000100" foes="00001111000110" cont="0"/>
        <request index="12" response="00001000000100" foes="00001111000110" cont="0"/>
        <request index="13" response="00001000111100" foes="00001100111110" cont="1"/>
    </junction>
    <junction id="N1" type="dead_end" x="400.00" y="400.00" incLanes="n1_out_0" intLanes="" shape="400.00,400.00 403.20,400.00 400.00,400.00"/>
    <junction id="N2" type="dead_end" x="800.00" y="400.00" incLanes="n2_out_0" intLanes="" shape="800.00,400.00 803.20,400.00 800.00,400.00"/>
    <junction id="N3" type="dead_end" x="1200.00" y="400.00" incLanes="n3_out_0" intLanes="" shape="1200.00,400.00 1203.20,400.00 1200.00,400.00"/>
    <junction id="N4" type="dead_end" x="1600.00" y="400.00" incLanes="n4_out_0" intLanes="" shape="1600.00,400.00 1603.20,400.00 1600.00,400.00"/>
    <junction id="S1" type="dead_end" x="400.00" y="0.00" incLanes="s1_out_0" intLanes="" shape="400.00,0.00 396.80,0.00 400.00,0.00"/>
    <junction id="S2" type="dead_end" x="800.00" y="0.00" incLanes="s2_out_0" intLanes="" shape="800.00,0.00 796.80,0.00 800.00,0.00"/>
    <junction id="S3" type="dead_end" x="1200.00" y="0.00" incLanes="s3_out_0" intLanes="" shape="1200.00,0.00 1196.80,0.00 1200.00,0.00"/>
    <junction id="S4" type="dead_end" x="1600.00" y="0.00" incLanes="s4_out_0" intLanes="" shape="1600.00,0.00 1596.80,0.00 1600.00,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="200.00" incLanes="wb4_0 wb4_1" intLanes="" shape="0.00,200.00 0.00,206.40 0.00,200.00"/>

    <junction id=":J1_14_0" type="internal" x="399.06" y="204.89" incLanes=":J1_2_0 s1_in_0" intLanes=":J1_4_0 :J1_4_1 :J1_6_0 :J1_7_0 :J1_8_0 :J1_11_0 :J1_11_1 :J1_13_0"/>
    <junction id=":J1_15_0" type="internal" x="403.56" y="200.89" incLanes=":J1_6_0 eb0_0 eb0_1" intLanes=":J1_1_0 :J1_2_0 :J1_8_0 :J1_9_0 :J1_10_0 :J1_11_0 :J1_11_1"/>
    <junction id=":J1_16_0" type="internal" x="400.94" y="195.11" incLanes=":J1_9_0 n1_in_0" intLanes=":J1_0_0 :J1_1_0 :J1_4_0 :J1_4_1 :J1_6_0 :J1_11_0 :J1_11_1 :J1_13_0"/>
    <junction id=":J1_17_0" type="internal" x="396.44" y="199.11" incLanes=":J1_13_0 wb3_0 wb3_1" intLanes=":J1_1_0 :J1_2_0 :J1_3_0 :J1_4_0 :J1_4_1 :J1_8_0 :J1_9_0"/>
    <junction id=":J2_14_0" type="internal" x="799.06" y="204.89" incLanes=":J2_2_0 s2_in_0" intLanes=":J2_4_0 :J2_4_1 :J2_6_0 :J2_7_0 :J2_8_0 :J2_11_0 :J2_11_1 :J2_13_0"/>
    <junction id=":J2_15_0" type="internal" x="803.56" y="200.89" incLanes=":J2_6_0 eb1_0 eb1_1" intLanes=":J2_1_0 :J2_2_0 :J2_8_0 :J2_9_0 :J2_10_0 :J2_11_0 :J2_11_1"/>
    <junction id=":J2_16_0" type="internal" x="800.94" y="195.11" incLanes=":J2_9_0 n2_in_0" intLanes=":J2_0_0 :J2_1_0 :J2_4_0 :J2_4_1 :J2_6_0 :J2_11_0 :J2_11_1 :J2_13_0"/>
    <junction id=":J2_17_0" type="internal" x="796.44" y="199.11" incLanes=":J2_13_0 wb2_0 wb2_1" intLanes=":J2_1_0 :J2_2_0 :J2_3_0 :J2_4_0 :J2_4_1 :J2_8_0 :J2_9_0"/>
    <junction id=":J3_14_0" type="internal" x="1199.06" y="204.89" incLanes=":J3_2_0 s3_in_0" intLanes=":J3_4_0 :J3_4_1 :J3_6_0 :J3_7_0 :J3_8_0 :J3_11_0 :J3_11_1 :J3_13_0"/>
    <junction id=":J3_15_0" type="internal" x="1203.56" y="200.89" incLanes=":J3_6_0 eb2_0 eb2_1" intLanes=":J3_1_0 :J3_2_0 :J3_8_0 :J3_9_0 :J3_10_0 :J3_11_0 :J3_11_1"/>
    <junction id=":J3_16_0" type="internal" x="1200.94" y="195.11" incLanes=":J3_9_0 n3_in_0" intLanes=":J3_0_0 :J3_1_0 :J3_4_0 :J3_4_1 :J3_6_0 :J3_11_0 :J3_11_1 :J3_13_0"/>
    <junction id=":J3_17_0" type="internal" x="1196.44" y="199.11" incLanes=":J3_13_0 wb1_0 wb1_1" intLanes=":J3_1_0 :J3_2_0 :J3_3_0 :J3_4_0 :J3_4_1 :J3_8_0 :J3_9_0"/>
    <junction id=":J4_14_0" type="internal" x="1599.06" y="204.89" incLanes=":J4_2_0 s4_in_0" intLanes=":J4_4_0 :J4_4_1 :J4_6_0 :J4_7_0 :J4_8_0 :J4_11_0 :J4_11_1 :J4_13_0"/>
    <junction id=":J4_15_0" type="internal" x="1603.56" y="200.89" incLanes=":J4_6_0 eb3_0 eb3_1" intLanes=":J4_1_0 :J4_2_0 :J4_8_0 :J4_9_0 :J4_10_0 :J4_11_0 :J4_11_1"/>
    <junction id=":J4_16_0" type="internal" x="1600.94" y="195.11" incLanes=":J4_9_0 n4_in_0" intLanes=":J4_0_0 :J4_1_0 :J4_4_0 :J4_4_1 :J4_6_0 :J4_11_0 :J4_11_1 :J4_13_0"/>
    <junction id=":J4_17_0" type="internal" x="1596.44" y="199.11" incLanes=":J4_13_0 wb0_0 wb0_1" intLanes=":J4_1_0 :J4_2_0 :J4_3_0 :J4_4_0 :J4_4_1 :J4_8_0 :J4_9_0"/>

    <connection from="eb0" to="s1_out" fromLane="0" toLane="0" via=":J1_10_0" tl="J1" linkIndex="10" dir="r" state="O"/>
    <connection from="eb0" to="eb1" fromLane="0" toLane="0" via=":J1_11_0" tl="J1" linkIndex="11" dir="s" state="O"/>
    <connection from="eb0" to="eb1" fromLane="1" toLane="1" via=":J1_11_1" tl="J1" linkIndex="12" dir="s" state="O"/>
    <connection from="eb0" to="n1_out" fromLane="1" toLane="0" via=":J1_13_0" tl="J1" linkIndex="13" dir="l" state="o"/>
    <connection from="eb1" to="s2_out" fromLane="0" toLane="0" via=":J2_10_0" tl="J2" linkIndex="10" dir="r" state="O"/>
    <connection from="eb1" to="eb2" fromLane="0" toLane="0" via=":J2_11_0" tl="J2" linkIndex="11" dir="s" state="O"/>
    <connection from="eb1" to="eb2" fromLane="1" toLane="1" via=":J2_11_1" tl="J2" linkIndex="12" dir="s" state="O"/>
    <connection from="eb1" to="n2_out" fromLane="1" toLane="0" via=":J2_13_0" tl="J2" linkIndex="13" dir="l" state="o"/>
    <connection from="eb2" to="s3_out" fromLane="0" toLane="0" via=":J3_10_0" tl="J3" linkIndex="10" dir="r" state="O"/>
    <connection from="eb2" to="eb3" fromLane="0" toLane="0" via=":J3_11_0" tl="J3" linkIndex="11" dir="s" state="O"/>
    <connection from="eb2" to="eb3" fromLane="1" toLane="1" via=":J3_11_1" tl="J3" linkIndex="12" dir="s" state="O"/>
    <connection from="eb2" to="n3_out" fromLane="1" toLane="0" via=":J3_13_0" tl="J3" linkIndex="13" dir="l" state="o"/>
    <connection from="eb3" to="s4_out" fromLane="0" toLane="0" via=":J4_10_0" tl="J4" linkIndex="10" dir="r" state="O"/>
    <connection from="eb3" to="eb4" fromLane="0" toLane="0" via=":J4_11_0" tl="J4" linkIndex="11" dir="s" state="O"/>
    <connection from="eb3" to="eb4" fromLane="1" toLane="1" via=":J4_11_1" tl="J4" linkIndex="12" dir="s" state="O"/>
    <connection from="eb3" to="n4_out" fromLane="1" toLane="0" via=":J4_13_0" tl="J4" linkIndex="13" dir="l" state="o"/>
    <connection from="n1_in" to="wb4" fromLane="0" toLane="0" via=":J1_0_0" tl="J1" linkIndex="0" dir="r" state="o"/>
    <connection from="n1_in" to="s1_out" fromLane="0" toLane="0" via=":J1_1_0" tl="J1" linkIndex="1" dir="s" state="o"/>
    <connection from="n1_in" to="eb1" fromLane="0" toLane="1" via=":J1_2_0" tl="J1" linkIndex="2" dir="l" state="o"/>
    <connection from="n2_in" to="wb3" fromLane="0" toLane="0" via=":J2_0_0" tl="J2" linkIndex="0" dir="r" state="o"/>
    <connection from="n2_in" to="s2_out" fromLane="0" toLane="0" via=":J2_1_0" tl="J2" linkIndex="1" dir="s" state="o"/>
    <connection from="n2_in" to="eb2" fromLane="0" toLane="1" via=":J2_2_0" tl="J2" linkIndex="2" dir="l" state="o"/>
    <connection from="n3_in" to="wb2" fromLane="0" toLane="0" via=":J3_0_0" tl="J3" linkIndex="0" dir="r" state="o"/>
    <connection from="n3_in" to="s3_out" fromLane="0" toLane="0" via=":J3_1_0" tl="J3" linkIndex="1" dir="s" state="o"/>
    <connection from="n3_in" to="eb3" fromLane="0" toLane="1" via=":J3_2_0" tl="J3" linkIndex="2" dir="l" state="o"/>
    <connection from="n4_in" to="wb1" fromLane="0" toLane="0" via=":J4_0_0" tl="J4" linkIndex="0" dir="r" state="o"/>
    <connection from="n4_in" to="s4_out" fromLane="0" toLane="0" via=":J4_1_0" tl="J4" linkIndex="1" dir="s" state="o"/>
    <connection from="n4_in" to="eb4" fromLane="0" toLane="1" via=":J4_2_0" tl="J4" linkIndex="2" dir="l" state="o"/>
    <connection from="s1_in" to="eb1" fromLane="0" toLane="0" via=":J1_7_0" tl="J1" linkIndex="7" dir="r" state="o"/>
    <connection from="s1_in" to="n1_out" fromLane="0" toLane="0" via=":J1_8_0" tl="J1" linkIndex="8" dir="s" state="o"/>
    <connection from="s1_in" to="wb4" fromLane="0" toLane="1" via=":J1_9_0" tl="J1" linkIndex="9" dir="l" state="o"/>
    <connection from="s2_in" to="eb2" fromLane="0" toLane="0" via=":J2_7_0" tl="J2" linkIndex="7" dir="r" state="o"/>
    <connection from="s2_in" to="n2_out" fromLane="0" toLane="0" via=":J2_8_0" tl="J2" linkIndex="8" dir="s" state="o"/>
    <connection from="s2_in" to="wb3" fromLane="0" toLane="1" via=":J2_9_0" tl="J2" linkIndex="9" dir="l" state="o"/>
    <connection from="s3_in" to="eb3" fromLane="0" toLane="0" via=":J3_7_0" tl="J3" linkIndex="7" dir="r" state="o"/>
    <connection from="s3_in" to="n3_out" fromLane="0" toLane="0" via=":J3_8_0" tl="J3" linkIndex="8" dir="s" state="o"/>
    <connection from="s3_in" to="wb2" fromLane="0" toLane="1" via=":J3_9_0" tl="J3" linkIndex="9" dir="l" state="o"/>
    <connection from="s4_in" to="eb4" fromLane="0" toLane="0" via=":J4_7_0" tl="J4" linkIndex="7" dir="r" state="o"/>
    <connection from="s4_in" to="n4_out" fromLane="0" toLane="0" via=":J4_8_0" tl="J4" linkIndex="8" dir="s" state="o"/>
    <connection from="s4_in" to="wb1" fromLane="0" toLane="1" via=":J4_9_0" tl="J4" linkIndex="9" dir="l" state="o"/>
    <connection from="wb0" to="n4_out" fromLane="0" toLane="0" via=":J4_3_0" tl="J4" linkIndex="3" dir="r" state="O"/>
    <connection from="wb0" to="wb1" fromLane="0" toLane="0" via=":J4_4_0" tl="J4" linkIndex="4" dir="s" state="O"/>
    <connection from="wb0" to="wb1" fromLane="1" toLane="1" via=":J4_4_1" tl="J4" linkIndex="5" dir="s" state="O"/>
    <connection from="wb0" to="s4_out" fromLane="1" toLane="0" via=":J4_6_0" tl="J4" linkIndex="6" dir="l" state="o"/>
    <connection from="wb1" to="n3_out" fromLane="0" toLane="0" via=":J3_3_0" tl="J3" linkIndex="3" dir="r" state="O"/>
    <connection from="wb1" to="wb2" fromLane="0" toLane="0" via=":J3_4_0" tl="J3" linkIndex="4" dir="s" state="O"/>
    <connection from="wb1" to="wb2" fromLane="1" toLane="1" via=":J3_4_1" tl="J3" linkIndex="5" dir="s" state="O"/>
    <connection from="wb1" to="s3_out" fromLane="1" toLane="0" via=":J3_6_0" tl="J3" linkIndex="6" dir="l" state="o"/>
    <connection from="wb2" to="n2_out" fromLane="0" toLane="0" via=":J2_3_0" tl="J2" linkIndex="3" dir="r" state="O"/>
    <connection from="wb2" to="wb3" fromLane="0" toLane="0" via=":J2_4_0" tl="J2" linkIndex="4" dir="s" state="O"/>
    <connection from="wb2" to="wb3" fromLane="1" toLane="1" via=":J2_4_1" tl="J2" linkIndex="5" dir="s" state="O"/>
    <connection from="wb2" to="s2_out" fromLane="1" toLane="0" via=":J2_6_0" tl="J2" linkIndex="6" dir="l" state="o"/>
    <connection from="wb3" to="n1_out" fromLane="0" toLane="0" via=":J1_3_0" tl="J1" linkIndex="3" dir="r" state="O"/>
    <connection from="wb3" to="wb4" fromLane="0" toLane="0" via=":J1_4_0" tl="J1" linkIndex="4" dir="s" state="O"/>
    <connection from="wb3" to="wb4" fromLane="1" toLane="1" via=":J1_4_1" tl="J1" linkIndex="5" dir="s" state="O"/>
    <connection from="wb3" to="s1_out" fromLane="1" toLane="0" via=":J1_6_0" tl="J1" linkIndex="6" dir="l" state="o"/>

    <connection from=":J1_0" to="wb4" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J1_1" to="s1_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J1_2" to="eb1" fromLane="0" toLane="1" via=":J1_14_0" dir="l" state="m"/>
    <connection from=":J1_14" to="eb1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":J1_3" to="n1_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J1_4" to="wb4" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J1_4" to="wb4" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":J1_6" to="s1_out" fromLane="0" toLane="0" via=":J1_15_0" dir="l" state="m"/>
    <connection from=":J1_15" to="s1_out" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":J1_7" to="eb1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J1_8" to="n1_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J1_9" to="wb4" fromLane="0" toLane="1" via=":J1_16_0" dir="l" state="m"/>
    <connection from=":J1_16" to="wb4" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":J1_10" to="s1_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J1_11" to="eb1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J1_11" to="eb1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":J1_13" to="n1_out" fromLane="0" toLane="0" via=":J1_17_0" dir="l" state="m"/>
    <connection from=":J1_17" to="n1_out" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":J2_0" to="wb3" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J2_1" to="s2_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J2_2" to="eb2" fromLane="0" toLane="1" via=":J2_14_0" dir="l" state="m"/>
    <connection from=":J2_14" to="eb2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":J2_3" to="n2_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J2_4" to="wb3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J2_4" to="wb3" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":J2_6" to="s2_out" fromLane="0" toLane="0" via=":J2_15_0" dir="l" state="m"/>
    <connection from=":J2_15" to="s2_out" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":J2_7" to="eb2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J2_8" to="n2_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J2_9" to="wb3" fromLane="0" toLane="1" via=":J2_16_0" dir="l" state="m"/>
    <connection from=":J2_16" to="wb3" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":J2_10" to="s2_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J2_11" to="eb2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J2_11" to="eb2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":J2_13" to="n2_out" fromLane="0" toLane="0" via=":J2_17_0" dir="l" state="m"/>
    <connection from=":J2_17" to="n2_out" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":J3_0" to="wb2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J3_1" to="s3_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J3_2" to="eb3" fromLane="0" toLane="1" via=":J3_14_0" dir="l" state="m"/>
    <connection from=":J3_14" to="eb3" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":J3_3" to="n3_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J3_4" to="wb2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J3_4" to="wb2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":J3_6" to="s3_out" fromLane="0" toLane="0" via=":J3_15_0" dir="l" state="m"/>
    <connection from=":J3_15" to="s3_out" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":J3_7" to="eb3" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J3_8" to="n3_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J3_9" to="wb2" fromLane="0" toLane="1" via=":J3_16_0" dir="l" state="m"/>
    <connection from=":J3_16" to="wb2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":J3_10" to="s3_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J3_11" to="eb3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J3_11" to="eb3" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":J3_13" to="n3_out" fromLane="0" toLane="0" via=":J3_17_0" dir="l" state="m"/>
    <connection from=":J3_17" to="n3_out" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":J4_0" to="wb1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J4_1" to="s4_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J4_2" to="eb4" fromLane="0" toLane="1" via=":J4_14_0" dir="l" state="m"/>
    <connection from=":J4_14" to="eb4" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":J4_3" to="n4_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J4_4" to="wb1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J4_4" to="wb1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":J4_6" to="s4_out" fromLane="0" toLane="0" via=":J4_15_0" dir="l" state="m"/>
    <connection from=":J4_15" to="s4_out" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":J4_7" to="eb4" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J4_8" to="n4_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J4_9" to="wb1" fromLane="0" toLane="1" via=":J4_16_0" dir="l" state="m"/>
    <connection from=":J4_16" to="wb1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":J4_10" to="s4_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J4_11" to="eb4" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J4_11" to="eb4" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":J4_13" to="n4_out" fromLane="0" toLane="0" via=":J4_17_0" dir="l" state="m"/>
    <connection from=":J4_17" to="n4_out" fromLane="0" toLane="0" dir="l" state="M"/>

</net>

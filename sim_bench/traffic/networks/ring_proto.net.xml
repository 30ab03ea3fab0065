<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T15:54:01.487237+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/eeec-net-ror2hk63/n.nod.xml"/>
        <edge-files value="/tmp/eeec-net-ror2hk63/e.edg.xml"/>
    </input>

    <output>
        <output-file value="/work/main/sim_bench/traffic/networks/ring_proto.net.xml"/>
        <output.street-names value="false"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

    <report>
        <no-warnings value="true"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="7.32,7.30" convBoundary="0.00,0.00,14.64,14.61" origBoundary="-7.32,-7.30,7.32,7.30" projParameter="!"/>

    <edge id=":A_0" function="internal">
        <lane id=":A_0_0" index="0" speed="10.00" length="0.22" shape="14.63,7.19 14.64,7.25 14.64,7.30 14.64,7.35 14.63,7.41"/>
    </edge>
    <edge id=":B_0" function="internal">
        <lane id=":B_0_0" index="0" speed="10.00" length="0.22" shape="0.01,7.41 0.00,7.35 0.00,7.30 0.00,7.25 0.01,7.19"/>
    </edge>

    <edge id="bot" from="B" to="A" priority="-1" spreadType="center" shape="0.00,7.30 0.07,6.31 0.27,5.33 0.61,4.39 1.07,3.50 1.64,2.68 2.32,1.95 3.10,1.32 3.95,0.80 4.87,0.41 5.83,0.14 6.82,0.00 7.82,0.00 8.81,0.14 9.77,0.41 10.69,0.80 11.54,1.32 12.32,1.95 13.00,2.68 13.58,3.50 14.04,4.39 14.37,5.33 14.57,6.31 14.64,7.30">
        <lane id="bot_0" index="0" speed="10.00" length="22.75" shape="0.01,7.19 0.07,6.31 0.27,5.33 0.61,4.39 1.07,3.50 1.64,2.68 2.32,1.95 3.10,1.32 3.95,0.80 4.87,0.41 5.83,0.14 6.82,0.00 7.82,0.00 8.81,0.14 9.77,0.41 10.69,0.80 11.54,1.32 12.32,1.95 13.00,2.68 13.58,3.50 14.04,4.39 14.37,5.33 14.57,6.31 14.63,7.19"/>
    </edge>
    <edge id="top" from="A" to="B" priority="-1" spreadType="center" shape="14.64,7.30 14.57,8.30 14.37,9.28 14.04,10.22 13.58,11.11 13.00,11.92 12.32,12.65 11.54,13.29 10.69,13.80 9.77,14.20 8.81,14.47 7.82,14.61 6.82,14.61 5.83,14.47 4.87,14.20 3.95,13.80 3.10,13.29 2.32,12.65 1.64,11.92 1.07,11.11 0.61,10.22 0.27,9.28 0.07,8.30 0.00,7.30">
        <lane id="top_0" index="0" speed="10.00" length="22.76" shape="14.63,7.41 14.57,8.30 14.37,9.28 14.04,10.22 13.58,11.11 13.00,11.92 12.32,12.65 11.54,13.29 10.69,13.80 9.77,14.20 8.81,14.47 7.82,14.61 6.82,14.61 5.83,14.47 4.87,14.20 3.95,13.80 3.10,13.29 2.32,12.65 1.64,11.92 1.07,11.11 0.61,10.22 0.27,9.28 0.07,8.30 0.01,7.41"/>
    </edge>

    <junction id="A" type="priority" x="14.64" y="7.30" incLanes="bot_0" intLanes=":A_0_0" shape="16.23,7.07 13.04,7.30 16.23,7.52 16.24,7.36 16.24,7.30 16.24,7.24">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="B" type="priority" x="0.00" y="7.30" incLanes="top_0" intLanes=":B_0_0" shape="-1.59,7.52 1.60,7.30 -1.59,7.07 -1.60,7.24 -1.60,7.30 -1.60,7.36">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>

    <connection from="bot" to="top" fromLane="0" toLane="0" via=":A_0_0" dir="s" state="M"/>
    <connection from="top" to="bot" fromLane="0" toLane="0" via=":B_0_0" dir="s" state="M"/>

    <connection from=":A_0" to="top" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_0" to="bot" fromLane="0" toLane="0" dir="s" state="M"/>

</net>

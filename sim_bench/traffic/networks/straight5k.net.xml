<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T15:54:01.723280+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/eeec-net-ssgzr7xf/n.nod.xml"/>
        <edge-files value="/tmp/eeec-net-ssgzr7xf/e.edg.xml"/>
    </input>

    <output>
        <output-file value="/work/main/sim_bench/traffic/networks/straight5k.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,5000.00,0.00" origBoundary="0.00,0.00,5000.00,0.00" projParameter="!"/>

    <edge id="road" from="a" to="b" priority="-1">
        <lane id="road_0" index="0" speed="45.00" length="5000.00" shape="0.00,-1.60 5000.00,-1.60"/>
    </edge>

    <junction id="a" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-3.20"/>
    <junction id="b" type="dead_end" x="5000.00" y="0.00" incLanes="road_0" intLanes="" shape="5000.00,-3.20 5000.00,0.00"/>

</net>

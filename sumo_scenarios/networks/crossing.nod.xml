<?xml version="1.0" encoding="UTF-8"?>
<!-- An unsignalised priority crossing: a major road W-E and a minor road S-N, 500 m arms. -->
<nodes>
    <node id="W" x="-500" y="0"/>
    <node id="E" x="500" y="0"/>
    <node id="S" x="0" y="-500"/>
    <node id="N" x="0" y="500"/>
    <node id="C" x="0" y="0" type="priority"/>
</nodes>

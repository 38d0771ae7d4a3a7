<?xml version="1.0" encoding="UTF-8"?>
<!-- A speed zone: 1.5 km at 30 m/s, 1.5 km at 16.67 m/s, then a right turn onto a side road. -->
<nodes>
    <node id="A" x="0" y="0"/>
    <node id="B" x="1500" y="0"/>
    <node id="C" x="3000" y="0"/>
    <node id="D" x="3000" y="-600"/>
</nodes>

<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane drop: a 3 km freeway that narrows from 3 lanes to 2 at x = 2000 m (the rightmost lane,
     index 0, ends there; its vehicles must merge left). A bottleneck without a ramp: the merge
     manoeuvres of the driven cars and the trucks are the only disturbance. -->
<nodes>
    <node id="start" x="0.0" y="0.0"/>
    <node id="drop" x="2000.0" y="0.0" type="priority"/>
    <node id="end" x="3000.0" y="0.0"/>
</nodes>

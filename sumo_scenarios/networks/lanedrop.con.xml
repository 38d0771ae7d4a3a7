<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane drop: lane 0 (rightmost) of "up" has no successor and ends at the drop node; lanes 1 and 2
     continue as lanes 0 and 1 of "down". -->
<connections>
    <connection from="up" to="down" fromLane="1" toLane="0"/>
    <connection from="up" to="down" fromLane="2" toLane="1"/>
</connections>

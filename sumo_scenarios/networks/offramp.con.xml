<?xml version="1.0" encoding="UTF-8"?>
<!-- Every freeway lane goes on; only the rightmost one also leads to the exit. -->
<connections>
    <connection from="ab" to="bc" fromLane="0" toLane="0"/>
    <connection from="ab" to="bc" fromLane="1" toLane="1"/>
    <connection from="ab" to="bc" fromLane="2" toLane="2"/>
    <connection from="ab" to="br" fromLane="0" toLane="0"/>
</connections>

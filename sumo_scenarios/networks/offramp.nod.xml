<?xml version="1.0" encoding="UTF-8"?>
<!-- Off-ramp: a 3-lane freeway (120 km/h) with a 1-lane exit (80 km/h) leaving from the rightmost
     lane at x = 1500 m; the freeway goes on to x = 3000 m. Exiting vehicles must reach the
     rightmost lane before the diverge. -->
<nodes>
    <node id="a" x="0" y="0"/>
    <node id="b" x="1500" y="0"/>
    <node id="c" x="3000" y="0"/>
    <node id="r" x="1900" y="-150"/>
</nodes>

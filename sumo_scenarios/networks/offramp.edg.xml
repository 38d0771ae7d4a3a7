<?xml version="1.0" encoding="UTF-8"?>
<!-- See offramp.nod.xml. -->
<edges>
    <edge id="ab" from="a" to="b" numLanes="3" speed="33.33"/>
    <edge id="bc" from="b" to="c" numLanes="3" speed="33.33"/>
    <edge id="br" from="b" to="r" numLanes="1" speed="22.22"/>
</edges>

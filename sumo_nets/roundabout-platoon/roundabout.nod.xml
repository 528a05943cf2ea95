<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP2 roundabout: centre (200, 200), ring radius 22 m, four arms of 150 m. -->
<nodes>
    <node id="RW" x="178.00" y="200.00" type="priority"/>
    <node id="W" x="28.00" y="200.00"/>
    <node id="RS" x="200.00" y="178.00" type="priority"/>
    <node id="S" x="200.00" y="28.00"/>
    <node id="RE" x="222.00" y="200.00" type="priority"/>
    <node id="E" x="372.00" y="200.00"/>
    <node id="RN" x="200.00" y="222.00" type="priority"/>
    <node id="N" x="200.00" y="372.00"/>
</nodes>

<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP4 roadworks: straight two-lane one-way road W->E along y = 0, 600 m. -->
<nodes>
    <node id="A" x="0.00" y="0.00"/>
    <node id="B" x="200.00" y="0.00" type="priority"/>
    <node id="C" x="360.00" y="0.00" type="priority"/>
    <node id="D" x="600.00" y="0.00"/>
</nodes>

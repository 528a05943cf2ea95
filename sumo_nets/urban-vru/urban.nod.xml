<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP1 urban street: main street W-E (300 m) with a side street N-S crossing it at C. -->
<nodes>
    <node id="W" x="0.00" y="100.00"/>
    <node id="C" x="150.00" y="100.00" type="priority"/>
    <node id="E" x="300.00" y="100.00"/>
    <node id="S" x="150.00" y="0.00"/>
    <node id="N" x="150.00" y="200.00"/>
</nodes>

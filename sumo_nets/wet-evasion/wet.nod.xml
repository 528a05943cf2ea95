<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP8 wet rural road W-E along y = 0, 500 m, with a mid-block pedestrian crossing at M. -->
<nodes>
    <node id="W" x="0.00" y="0.00"/>
    <node id="M" x="250.00" y="0.00" type="priority"/>
    <node id="E" x="500.00" y="0.00"/>
</nodes>

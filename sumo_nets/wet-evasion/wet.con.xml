<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP8 mid-block crossing at M over the west side (WM / MW). priority="false": vehicles keep
     right of way; the careless pedestrian in persons.rou.xml ignores them. -->
<connections>
    <crossing node="M" edges="WM MW" priority="false" width="3.00"/>
</connections>

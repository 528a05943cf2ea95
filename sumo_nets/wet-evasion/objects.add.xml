<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP8 occluder: a parked van (5 m x 2 m, 2.5 m high) on the ego's right, on the south
     footpath just west of the crossing (x = 241..246 m; the crossing spans x = 248.5..251.5 m).
     It hides the pedestrian waiting at the kerb until the pedestrian steps onto the road. -->
<additional>
    <poly id="van" type="occluder" shape="241.00,-5.60 246.00,-5.60 246.00,-3.60 241.00,-3.60 241.00,-5.60"
          fill="1" layer="1" color="0.85,0.85,0.9">
        <param key="height" value="2.5"/>
    </poly>
</additional>

<?xml version="1.0" encoding="UTF-8"?>
<!-- EXP1 zebra crossings (priority="true": vehicles yield to pedestrians) over all four arms of C.
     The west one (over main_WC / main_CW) is where the ego meets the crossing pedestrians. -->
<connections>
    <crossing node="C" edges="main_WC main_CW" priority="true" width="4.00"/>
    <crossing node="C" edges="main_CE main_EC" priority="true" width="4.00"/>
    <crossing node="C" edges="side_SC side_CS" priority="true" width="4.00"/>
    <crossing node="C" edges="side_NC side_CN" priority="true" width="4.00"/>
</connections>

<?xml version='1.0' encoding='UTF-8'?>
<!-- ballscrew_ros: Figs 11-14 (error µm, torque N·m, s and s_c, travel, latency) and the §7 circle (axes x, y).
     The ROS series (torque, s, s_c, θ) open from any bag; the derived ones (/live/...) from the MCAP file the live
     node writes with mcap:=FILE (doc/live.md). -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab containers="1" tab_name="axis (Figs 11-14)">
   <Container>
    <DockSplitter orientation="-" sizes="0.25;0.25;0.25;0.25" count="4">
     <DockArea name="tracking error (µm)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/live/tracking/error_um" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="control input u (N·m)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/torque_command/screw/effort" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="sliding surfaces s, s_c">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/controller_state/s/position" color="#2ca02c"/>
       <curve name="/controller_state/s_c/position" color="#9467bd"/>
      </plot>
     </DockArea>
     <DockSplitter orientation="|" sizes="0.5;0.5" count="2">
      <DockArea name="travel x, reference x_r (mm)">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
        <limitY/>
        <curve name="/live/tracking/x_mm" color="#1f77b4"/>
        <curve name="/live/tracking/x_ref_mm" color="#ff7f0e"/>
       </plot>
      </DockArea>
      <DockArea name="state → command latency (µs)">
       <plot mode="TimeSeries" style="LinesAndDots" flip_x="false" flip_y="false">
        <range left="0.000000" right="1.000000" bottom="0.000000" top="1000.000000"/>
        <limitY/>
        <curve name="/live/latency/latency_us_p50" color="#17becf"/>
        <curve name="/live/latency/latency_us_p99" color="#bcbd22"/>
       </plot>
      </DockArea>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="circle (axes x, y)">
   <Container>
    <DockSplitter orientation="|" sizes="0.5;0.5" count="2">
     <DockArea name="§7 circle: y against x (mm)">
      <plot mode="XYPlot" style="Lines" flip_x="false" flip_y="false">
       <range left="-1.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="circle" curve_x="/live/xy/x_mm" curve_y="/live/xy/y_mm" color="#1f77b4"/>
       <curve name="reference" curve_x="/live/xy/x_ref_mm" curve_y="/live/xy/y_ref_mm" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockSplitter orientation="-" sizes="0.5;0.5" count="2">
      <DockArea name="tracking error of x, y (µm)">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
        <limitY/>
        <curve name="/x/live/tracking/error_um" color="#1f77b4"/>
        <curve name="/y/live/tracking/error_um" color="#d62728"/>
       </plot>
      </DockArea>
      <DockArea name="control input of x, y (N·m)">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
        <limitY/>
        <curve name="/x/torque_command/screw/effort" color="#1f77b4"/>
        <curve name="/y/torque_command/screw/effort" color="#d62728"/>
       </plot>
      </DockArea>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <previouslyLoaded_Datafiles/>
 <customMathEquations/>
 <snippets/>
</root>

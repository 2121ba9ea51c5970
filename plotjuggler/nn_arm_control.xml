<?xml version='1.0' encoding='UTF-8'?>
<!-- PlotJuggler layout of an nn_arm_control bag (per joint: position vs reference, error, effort).
     Curve names as PlotJuggler's ROS 2 parser names them: /joint_states/<joint>/position.
     /tracking_error is in the copy that arm_bag_report writes with its foxglove option.
     Time axis: the log times, which are simulated time in a lockstep bag (time_basis sim_time).
     Tab status: power (data[1]) and load (data[2]) of /arm_status/values, the fields named in the
     bag's /arm_run layout (sample, power, load); each MRAC joint's variant in force (data[2] of
     /<joint>_controller/status/values: sample, command.<joint>, variant, ... as the controller's
     latched /<joint>_controller/status/layout names them). Tab mrac: per joint the rest of the MRAC
     record in that layout's order, data[3] a1 to data[10] switched. -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="joint_1" containers="1">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333334">
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/joint_states/joint_1/position" color="#1f77b4"/>
       <curve name="/reference/points[0]/positions[0]" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/tracking_error/joint_1/position" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/joint_states/joint_1/effort" color="#1f77b4"/>
       <curve name="/joint_commands/joint_1/effort" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="joint_2" containers="1">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333334">
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/joint_states/joint_2/position" color="#1f77b4"/>
       <curve name="/reference/points[0]/positions[1]" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/tracking_error/joint_2/position" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/joint_states/joint_2/effort" color="#1f77b4"/>
       <curve name="/joint_commands/joint_2/effort" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="joint_3" containers="1">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333334">
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/joint_states/joint_3/position" color="#1f77b4"/>
       <curve name="/reference/points[0]/positions[2]" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/tracking_error/joint_3/position" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/joint_states/joint_3/effort" color="#1f77b4"/>
       <curve name="/joint_commands/joint_3/effort" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="status" containers="1">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333333">
     <DockArea name="...">
      <plot mode="TimeSeries" style="Steps" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-0.100000" top="1.100000"/>
       <limitY/>
       <curve name="/arm_status/values/data[1]" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot mode="TimeSeries" style="Steps" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-0.100000" top="1.100000"/>
       <limitY/>
       <curve name="/arm_status/values/data[2]" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot mode="TimeSeries" style="Steps" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="0.500000" top="3.500000"/>
       <limitY/>
       <curve name="/joint_1_controller/status/values/data[2]" color="#1f77b4"/>
       <curve name="/joint_2_controller/status/values/data[2]" color="#d62728"/>
       <curve name="/joint_3_controller/status/values/data[2]" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="mrac" containers="1">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333333">
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/joint_1_controller/status/values/data[3]" color="#1f77b4"/>
       <curve name="/joint_1_controller/status/values/data[4]" color="#d62728"/>
       <curve name="/joint_1_controller/status/values/data[5]" color="#2ca02c"/>
       <curve name="/joint_1_controller/status/values/data[6]" color="#ff7f0e"/>
       <curve name="/joint_1_controller/status/values/data[7]" color="#9467bd"/>
       <curve name="/joint_1_controller/status/values/data[8]" color="#8c564b"/>
       <curve name="/joint_1_controller/status/values/data[9]" color="#e377c2"/>
       <curve name="/joint_1_controller/status/values/data[10]" color="#7f7f7f"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/joint_2_controller/status/values/data[3]" color="#1f77b4"/>
       <curve name="/joint_2_controller/status/values/data[4]" color="#d62728"/>
       <curve name="/joint_2_controller/status/values/data[5]" color="#2ca02c"/>
       <curve name="/joint_2_controller/status/values/data[6]" color="#ff7f0e"/>
       <curve name="/joint_2_controller/status/values/data[7]" color="#9467bd"/>
       <curve name="/joint_2_controller/status/values/data[8]" color="#8c564b"/>
       <curve name="/joint_2_controller/status/values/data[9]" color="#e377c2"/>
       <curve name="/joint_2_controller/status/values/data[10]" color="#7f7f7f"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0.000000" right="1.000000" bottom="-1.000000" top="1.000000"/>
       <limitY/>
       <curve name="/joint_3_controller/status/values/data[3]" color="#1f77b4"/>
       <curve name="/joint_3_controller/status/values/data[4]" color="#d62728"/>
       <curve name="/joint_3_controller/status/values/data[5]" color="#2ca02c"/>
       <curve name="/joint_3_controller/status/values/data[6]" color="#ff7f0e"/>
       <curve name="/joint_3_controller/status/values/data[7]" color="#9467bd"/>
       <curve name="/joint_3_controller/status/values/data[8]" color="#8c564b"/>
       <curve name="/joint_3_controller/status/values/data[9]" color="#e377c2"/>
       <curve name="/joint_3_controller/status/values/data[10]" color="#7f7f7f"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
 <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins/>
 <previouslyLoaded_Datafiles/>
 <customMathEquations/>
 <snippets/>
</root>

<?xml version='1.0' encoding='UTF-8'?>
<!-- flexhil: the paper's four panels, the torques, the timing; open a run.mcap, then this layout -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="flexhil" containers="1">
   <Container>
    <DockSplitter orientation="-" count="4" sizes="0.25;0.25;0.25;0.25">
      <DockSplitter orientation="|" count="2" sizes="0.5;0.5">
       <DockArea name="Joint 1 error e1 (rad)">
        <plot style="Lines" flip_y="false" flip_x="false" mode="TimeSeries">
         <range top="1.000000" bottom="0.000000" left="0.000000" right="1.000000"/>
         <limitY/>
         <curve name="flexhil/telemetry/e_rad[0]" color="#9467bd"/>
        </plot>
       </DockArea>
       <DockArea name="Joint 2 error e2 (rad)">
        <plot style="Lines" flip_y="false" flip_x="false" mode="TimeSeries">
         <range top="1.000000" bottom="0.000000" left="0.000000" right="1.000000"/>
         <limitY/>
         <curve name="flexhil/telemetry/e_rad[1]" color="#9467bd"/>
        </plot>
       </DockArea>
      </DockSplitter>
      <DockSplitter orientation="|" count="2" sizes="0.5;0.5">
       <DockArea name="Contact force f_n, reference f_d (N)">
        <plot style="Lines" flip_y="false" flip_x="false" mode="TimeSeries">
         <range top="1.000000" bottom="0.000000" left="0.000000" right="1.000000"/>
         <limitY/>
         <curve name="flexhil/telemetry/force_desired_n" color="#000000"/>
         <curve name="flexhil/telemetry/force_estimate_n" color="#9467bd"/>
         <curve name="flexhil/truth/contact_force_n" color="#1f77b4"/>
        </plot>
       </DockArea>
       <DockArea name="Tip deflection w_E (m)">
        <plot style="Lines" flip_y="false" flip_x="false" mode="TimeSeries">
         <range top="1.000000" bottom="0.000000" left="0.000000" right="1.000000"/>
         <limitY/>
         <curve name="flexhil/sensor/tip_deflection_m" color="#9467bd"/>
         <curve name="flexhil/truth/tip_deflection_m" color="#1f77b4"/>
        </plot>
       </DockArea>
      </DockSplitter>
      <DockSplitter orientation="|" count="2" sizes="0.5;0.5">
       <DockArea name="Torques commanded and applied (N·m)">
        <plot style="Lines" flip_y="false" flip_x="false" mode="TimeSeries">
         <range top="1.000000" bottom="0.000000" left="0.000000" right="1.000000"/>
         <limitY/>
         <curve name="flexhil/command/tau_n_m[0]" color="#9467bd"/>
         <curve name="flexhil/command/tau_n_m[1]" color="#c5b0d5"/>
         <curve name="flexhil/truth/applied_torque_n_m[0]" color="#1f77b4"/>
         <curve name="flexhil/truth/applied_torque_n_m[1]" color="#aec7e8"/>
        </plot>
       </DockArea>
       <DockArea name="Timing (ns)">
        <plot style="Lines" flip_y="false" flip_x="false" mode="TimeSeries">
         <range top="1.000000" bottom="0.000000" left="0.000000" right="1.000000"/>
         <limitY/>
         <curve name="flexhil/command/sensor_to_command_ns[0]" color="#1f77b4"/>
         <curve name="flexhil/telemetry/compute_ns" color="#2ca02c"/>
        </plot>
       </DockArea>
      </DockSplitter>
      <DockSplitter orientation="|" count="2" sizes="0.5;0.5">
       <DockArea name="Command outcome (1 applied, 2 held, 3 safe action) and drive state (2 active)">
        <plot style="Lines" flip_y="false" flip_x="false" mode="TimeSeries">
         <range top="1.000000" bottom="0.000000" left="0.000000" right="1.000000"/>
         <limitY/>
         <curve name="flexhil/sensor/command" color="#d62728"/>
         <curve name="flexhil/sensor/drive_state" color="#000000"/>
        </plot>
       </DockArea>
       <DockArea name="Events (kind: see the schema or the message's kind_name)">
        <plot style="Lines" flip_y="false" flip_x="false" mode="TimeSeries">
         <range top="1.000000" bottom="0.000000" left="0.000000" right="1.000000"/>
         <limitY/>
         <curve name="flexhil/events/kind" color="#d62728"/>
        </plot>
       </DockArea>
      </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad MCAP"/>
 </Plugins>
 <customMathEquations/>
 <snippets/>
</root>

<?xml version="1.0" encoding="UTF-8"?>
<!--
  finhil DDS profile: LOCALHOST (the default). Confined to this host: shared memory + UDPv4 bound to 127.0.0.1
  only, Fast DDS's builtin transports OFF. Nothing leaves loopback (proved by the idl confinement test).
  Loaded explicitly by finhil::dds::Participant (explicit path > $FINHIL_DDS_PROFILE > this file).
  Topic QoS below is identical in lan.xml (checked by a test); the table is docs/dds-qos.md.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>finhil_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>finhil_udp_lo</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <TTL>1</TTL>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="finhil_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>finhil_shm</transport_id>
          <transport_id>finhil_udp_lo</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <!-- a dead participant is unmatched after 2 s (Fast DDS default: 20 s) -->
            <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- ======== topic QoS (keep identical in localhost.xml and lan.xml) ======== -->
    <!-- Plan: the whole schedule of a run, one instance per run_id; late joiners get it -->
    <data_writer profile_name="finhil/plan">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples><max_instances>256</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>100000000</nanosec></announcement_period></liveliness>
      </qos>
      <!-- reliable repair / acknowledgment within ~100 ms (Fast DDS default heartbeat: 3 s) -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <!-- Plan: the whole schedule of a run, one instance per run_id; late joiners get it -->
    <data_reader profile_name="finhil/plan">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples><max_instances>256</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <reliability><kind>RELIABLE</kind></reliability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>
    <!-- RunControl: arm/start/stop/abort, last 8 commands per run_id kept for late joiners -->
    <data_writer profile_name="finhil/run_control">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>2048</max_samples><max_instances>256</max_instances>
          <max_samples_per_instance>8</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>100000000</nanosec></announcement_period></liveliness>
      </qos>
      <!-- reliable repair / acknowledgment within ~100 ms (Fast DDS default heartbeat: 3 s) -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <!-- RunControl: arm/start/stop/abort, last 8 commands per run_id kept for late joiners -->
    <data_reader profile_name="finhil/run_control">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>2048</max_samples><max_instances>256</max_instances>
          <max_samples_per_instance>8</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <reliability><kind>RELIABLE</kind></reliability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>
    <!-- TruthBatch: plant ground truth in batches; the reporter needs every sample -> reliable, deep history -->
    <data_writer profile_name="finhil/truth">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1024</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>16384</max_samples><max_instances>16</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>VOLATILE</kind></durability>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>100000000</nanosec></announcement_period></liveliness>
      </qos>
      <!-- reliable repair / acknowledgment within ~100 ms (Fast DDS default heartbeat: 3 s) -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <!-- TruthBatch: plant ground truth in batches; the reporter needs every sample -> reliable, deep history -->
    <data_reader profile_name="finhil/truth">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1024</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>16384</max_samples><max_instances>16</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>VOLATILE</kind></durability>
        <reliability><kind>RELIABLE</kind></reliability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration></liveliness>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>
    <!-- TelemetryBatch: controller telemetry in batches; same reasoning as truth -->
    <data_writer profile_name="finhil/telemetry">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1024</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>16384</max_samples><max_instances>16</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>VOLATILE</kind></durability>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>100000000</nanosec></announcement_period></liveliness>
      </qos>
      <!-- reliable repair / acknowledgment within ~100 ms (Fast DDS default heartbeat: 3 s) -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <!-- Teleme
<?xml version="1.0" encoding="UTF-8"?>
<!--
  finhil DDS profile: LOCALHOST + DDS-SECURITY. Selected by `--security DIR` on finhil bench run and the nodes
  (DIR made by `finhil security init DIR`). Transports and topic QoS are those of localhost.xml (shared memory +
  UDPv4 on 127.0.0.1 only, builtin transports OFF; checked identical by a test), plus Fast DDS's builtin
  security plugins: PKI-DH authentication (ECDSA P-256 identities from DIR's CA), Access-Permissions (governance
  and per-role permissions signed by that CA) and AES-GCM-GMAC encryption. finhil::dds fills ${FINHIL_SECURITY_DIR}
  (absolute) and ${FINHIL_SECURITY_ROLE} (bench, plant, controller or observer) after verifying DIR.
  What this protects against and what it does not: docs/dds-qos.md "Security".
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
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.identity_ca</name><value>file://${FINHIL_SECURITY_DIR}/ca.cert.pem</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.identity_certificate</name><value>file://${FINHIL_SECURITY_DIR}/${FINHIL_SECURITY_ROLE}.cert.pem</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.private_key</name><value>file://${FINHIL_SECURITY_DIR}/${FINHIL_SECURITY_ROLE}.key.pem</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.permissions_ca</name><value>file://${FINHIL_SECURITY_DIR}/ca.cert.pem</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.governance</name><value>file://${FINHIL_SECURITY_DIR}/governance.p7s</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.permissions</name><value>file://${FINHIL_SECURITY_DIR}/${FINHIL_SECURITY_ROLE}.permissions.p7s</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>

    <!-- ======== topic QoS (keep identical in localhost.xml, lan.xml and secure.xml) ======== -->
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
    <!-- TelemetryBatch: controller telemetry in batches; same reasoning as truth -->
    <data_reader profile_name="finhil/telemetry">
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
    <!-- Design: the certificate the controller runs, one per run_id, transient-local -->
    <data_writer profile_name="finhil/design">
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
    <!-- Design: the certificate the controller runs, one per run_id, transient-local -->
    <data_reader profile_name="finhil/design">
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
    <!-- NodeStatus: heartbeat, one instance per node_name, published at >= 4 Hz (deadline 500 ms offered / 1 s requested) -->
    <data_writer profile_name="finhil/status">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>64</max_samples><max_instances>64</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <deadline><period><sec>0</sec><nanosec>500000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>100000000</nanosec></announcement_period></liveliness>
      </qos>
      <!-- reliable repair / acknowledgment within ~100 ms (Fast DDS default heartbeat: 3 s) -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <!-- NodeStatus: heartbeat, one instance per node_name, published at >= 4 Hz (deadline 500 ms offered / 1 s requested) -->
    <data_reader profile_name="finhil/status">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>64</max_samples><max_instances>64</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <reliability><kind>RELIABLE</kind></reliability>
        <deadline><period><sec>1</sec><nanosec>0</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration></liveliness>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>
    <!-- RunResult: one per run_id and node, transient-local -->
    <data_writer profile_name="finhil/result">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples><max_instances>1024</max_instances>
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
    <!-- RunResult: one per run_id and node, transient-local -->
    <data_reader profile_name="finhil/result">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples><max_instances>1024</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <reliability><kind>RELIABLE</kind></reliability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>
    <!-- LoadCommand: load-rig torque set-points, reliable stream -->
    <data_writer profile_name="finhil/load_command">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples><max_instances>16</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance><allocated_samples>16</allocated_samples>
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
    <!-- LoadCommand: load-rig torque set-points, reliable stream -->
    <data_reader profile_name="finhil/load_command">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples><max_instances>16</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance><allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <durability><kind>VOLATILE</kind></durability>
        <reliability><kind>RELIABLE</kind></reliability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration></liveliness>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>

# Parameters of recorder_node (davinci_experiments). Pass with
#   recorder_node --ros-args --params-file <share>/davinci_experiments/config/recorder.yaml \
#     -p output_dir:=bags/run1
# Topic names are relative: with -r __ns:=/arm1 they become /arm1/joint_states, ...
# (/clock stays global); a namespaced recorder needs the key /arm1/recorder_node (or
# /**/recorder_node) instead of recorder_node. See docs/recording.md.
recorder_node:
  ros__parameters:
    # Bag directory to create; must not exist. Empty: rosbag2_<date>-<time> in the cwd.
    output_dir: ''
    # Storage plugin: mcap (default) or sqlite3.
    storage: mcap
    # Topics to record (default: every topic of the graph).
    topics:
      - joint_states
      - effort_command
      - reference
      - reference_pose
      - tip_pose
      - reference_path
      - /clock
      - diagnostics
    # Simulated seconds per storage file. A SIGKILL loses at most the file being
    # written (this much simulated time); davinci-bag-recover restores the rest.
    roll_period_s: 2.0
    # Run configuration as a JSON object string, stored in the bag's custom_data
    # (run_config; run_name and controller keys are copied as their own entries).
    # On the command line quote it for YAML: -p "metadata_json:='{\"run_name\": \"pd\"}'"
    metadata_json: ''
    # expected_topics: topics that must carry messages (string list, no default): also
    # recorded; the recorder logs when all have publishers and lists those that got no
    # message in custom_data missing_expected_topics.
    #   expected_topics: [joint_states, reference]
    # Subscription history depth: absorbs bursts while a segment is being closed.
    queue_depth: 10000
    # Wall seconds between graph look-ups for topics not in the graph's table.
    discovery_period_s: 0.5
    # On SIGINT/SIGTERM: wall seconds at most to take queued messages before closing.
    drain_timeout_s: 2.0

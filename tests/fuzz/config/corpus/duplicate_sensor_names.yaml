sensors: [{name: a, type: hokuyo, hokuyo: {host: h}}, {name: a, type: kinect, kinect: {replay_path: "/nonexistent"}}]
inputs: {odometry: {enabled: true, source: dds}, joint_states: {enabled: true}}

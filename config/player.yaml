# Parameters of the force-bag player (gmss_ros/nodes/player.py).
#   ros2 run gmss_ros player --ros-args --params-file config/player.yaml -p bag:=<bag dir or .mcap>
# `bag` is left out on purpose: its default is the shipped example bag
# (share/gmss_ros/bags/galileo_liftoff when installed, else <repo>/bags/galileo_liftoff).
/**:
  ros__parameters:
    rate: 1.0                 # playback speed factor; 0 = as fast as the subscribers take it
    start_offset: 0.0         # s after the first sample
    duration: 0.0             # s to play, 0 = to the end
    loop: false               # restart at the end instead of exiting
    delay: 0.0                # s (wall clock) before the first block
    publish_clock: false      # rosgraph_msgs/Clock on /clock for use_sim_time nodes
    start_paused: false       # wait for ~/resume or ~/step
    block_size: 0             # samples per block, 0 = as recorded in the bag
    wait_for_subscribers: ["/lv/modal_force"]  # topics that need a matched subscription first ("topic:N": N of
                              # them); ["none"] plays without waiting
    wait_timeout: 60.0        # s to wait for them, then exit with code 3 (0 = forever)

# Parameters of the affordance_predictor nodes, with their defaults. Use it as it is or copy and edit it:
#   .venv/bin/affordance_suite --ros-args --params-file config/affordance_predictor.yaml
#   ros2 run affordance_predictor predictor_node --ros-args --params-file <share>/config/affordance_predictor.yaml
# Every value is checked at start-up; a bad one stops the node with the reason. Parameters marked
# 'live' can also be changed while the node runs (ros2 param set, or any SetParameters client);
# the others are read-only after start-up. Numeric parameters carry their allowed range in their
# descriptors (ros2 param describe NODE NAME): rate_hz 1-120, threads 1-64, and the solver's
# settings as given by their checks (e.g. alpha1-alpha3 0-10000, solve_budget_ms 0-1000).

place_node:
  ros__parameters:
    # scene file (YAML/JSON); empty = the shipped default room
    scene_file: ""
    # frame of every position in and out (z up, REP 103): poses stamped with another frame are
    # rejected and counted
    frame_id: "world"
    # MoGaze-style human URDF; empty = the shipped model
    urdf: ""
    # folder with the model weights; empty = the shipped weights
    models_dir: ""
    # cycle rate (Hz): a cycle starts on the first skeleton sample of each 1/rate_hz period of the
    # samples' stamps
    rate_hz: 20.0
    # torch CPU threads for this node
    threads: 1
    # subscribe to the mocap topics with reliable delivery (for lock-step replays, which publish
    # reliably; mocap drivers publish best effort, which this then cannot hear)
    mocap_reliable: false
    # placeability checkpoint in models_dir
    place_model: "place_mlp_penalty_free.pt"
    # place point: 'expected' (the mixture's mean over all surfaces, at the nearest spot where the object
    # can stand: the least expected squared error), 'surface' (the mean on the most likely surface) or
    # 'mode' (the most likely kernel on it)
    point_estimate: "expected"

grasp_node:
  ros__parameters:
    # scene file (YAML/JSON); empty = the shipped default room
    scene_file: ""
    # frame of every position in and out (z up, REP 103): poses stamped with another frame are
    # rejected and counted
    frame_id: "world"
    # MoGaze-style human URDF; empty = the shipped model
    urdf: ""
    # folder with the model weights; empty = the shipped weights
    models_dir: ""
    # cycle rate (Hz): a cycle starts on the first skeleton sample of each 1/rate_hz period of the
    # samples' stamps
    rate_hz: 20.0
    # torch CPU threads for this node
    threads: 1
    # subscribe to the mocap topics with reliable delivery (for lock-step replays, which publish
    # reliably; mocap drivers publish best effort, which this then cannot hear)
    mocap_reliable: false
    # graspability density: 'gaussian' or 'vmf'
    grasp_head: "gaussian"

predictor_node:
  ros__parameters:
    # scene file (YAML/JSON); empty = the shipped default room
    scene_file: ""
    # frame of every position in and out (z up, REP 103): poses stamped with another frame are
    # rejected and counted
    frame_id: "world"
    # MoGaze-style human URDF; empty = the shipped model
    urdf: ""
    # folder with the model weights; empty = the shipped weights
    models_dir: ""
    # cycle rate (Hz): a cycle starts on the first skeleton sample of each 1/rate_hz period of the
    # samples' stamps
    rate_hz: 20.0
    # torch CPU threads for this node
    threads: 1
    # subscribe to the mocap topics with reliable delivery (for lock-step replays, which publish
    # reliably; mocap drivers publish best effort, which this then cannot hear)
    mocap_reliable: false
    # prefix of the link names in /human_description
    link_prefix: "human_"
    # weight of ||delta||^2 (stay close to the network's prediction) [live]
    alpha1: 1.0
    # weight of the squared wrist-to-goal distance at the goal step (> 0) [live]
    alpha2: 30.0
    # weight of the squared distance of the base (x, y) from where the stance model expects the
    # person to stand at the goal step (0 = the wrist goal alone, the paper's objective) [live]
    alpha3: 30.0
    # weights of ||delta_t||^2 over the horizon: ramp (late controls cheap, the bend grows towards
    # the goal) or uniform (the paper's ||delta||^2) [live]
    controls: "ramp"
    # most Gauss-Newton linearisations (adjoint passes) per cycle (0 = never condition on goals)
    # [live]
    max_iterations: 4
    # a goal older than this (by its stamp) is not used [live]
    goal_timeout_s: 0.5
    # time budget of one goal solve: the optimiser's updates stop after it and the best controls
    # so far are used (0 = no budget; not applied with use_sim_time or offline) [live]
    solve_budget_ms: 20.0
    # the solve also stops once what is left to gain is below the cost of missing the wrist goal
    # by this much, alpha2 * tolerance_m^2 (the goals themselves are off by centimetres; 0 = the
    # relative test alone) [live]
    tolerance_m: 0.005
    # share of the path model's correction of the base (x, y, heading) applied to a prediction
    # that no goal conditions (0 = the network's own path; needs a motion_path.pt and the scene)
    # [live]
    path_weight: 1.0
    # share of the path model's correction of the base applied after the goal step of a
    # conditioned prediction, where the goal no longer holds the body (0 = the solved path; needs a
    # motion_path.pt and the scene) [live]
    path_after_goal: 1.0
    # after the goal step of a conditioned prediction it goes over to the unconditioned one (the
    # network's with the path model's base) linearly within this time: the goal says where the hand
    # is at the contact, not where the body goes after it (0 = the solved path to the end) [live]
    goal_release_s: 0.5
    # with goal_release_s, the solved path is kept this long after the goal step before the release
    # begins (the expected contact may come late) [live]
    goal_release_after_s: 0.25
    # a grasp goal goes this much after the expected contact: the hand holds the object before it
    # moves it (0.25 s, the median on the generated training people), so the wrist stays at the
    # object until the object moves [live]
    grasp_hold_s: 0.25
    # within this time of a grasp contact the wrist goal moves from the grasp model's point to where
    # the wrist is now, linearly in the time to contact: the hand arriving at the object says where
    # it grasps better than the model's centimetres (0 = the model's point to the end) [live]
    arrival_blend_s: 0.25
    # within this time of a placement the wrist goal (the place point plus the wrist's offset from
    # the carried object, turned) moves to where the wrist is now, linearly in the time to contact:
    # the hand slowing into its place says where it puts the object down better than the place
    # model's centimetres (on the generated training people the wrist is 0.8 cm from its place 0.1
    # s before the contact and 13 cm 0.3 s before, median; the place point is off by 4-5 cm there;
    # 0 = the model's point to the end) [live]
    place_arrival_s: 0.4
    # a grasp's prediction has the wrist arrive at its goal this long before the goal step and
    # wait there, the whole body with it (at most grasp_hold_s: the goal step lies that long after
    # the expected contact, and through the hold the hand is at the object); the last steps of the
    # way there are re-timed to arrive sooner, so a contact that comes sooner than expected finds
    # the wrist there (0 = the solved path as it is, the wrist passing the goal at the goal step)
    # [live]
    grasp_dwell_s: 0.25
    # a placement's prediction has the wrist arrive at its goal this long before the goal step and
    # hold it there, the whole body with it, the last steps of the way re-timed to arrive sooner:
    # the hand slows into the contact (on the generated training people the wrist is within 1 cm
    # of its place at the contact from 0.1 s before it and 2.3 cm 0.15 s before, median), and the
    # expected time runs late before placements, so a contact that comes sooner finds the wrist
    # there (0 = as solved) [live]
    place_dwell_s: 0.15
    # a placement's prediction also holds the wrist (and the whole body) at the goal this long
    # after the goal step, the path after it delayed by as much: the hand rests while it lets go
    # (0 = no hold after) [live]
    place_dwell_after_s: 0.0
    # share of the heading change that the previous prediction expects by a placement turning the
    # wrist's offset from the carried object in the placement's wrist goal (the object turns with
    # the body; 0 = the offset as it is now) [live]
    place_turn: 1.0
    # the heading at a placement that turns the wrist's offset from the carried object in its wrist
    # goal: prediction (the previous prediction's, by place_turn), stance (facing the place point
    # from the stance model's stance, the point place_lateral_m to the right of the heading line)
    # or both (the mean of the two turns; the stance's alone without a previous prediction) [live]
    place_heading: both
    # with place_heading stance or both, how far to the right of the heading line the place
    # point lies at the placement (0.12 m, the median on the generated training people) [live]
    place_lateral_m: 0.12
    # with place_heading stance or both, a placement expected this soon or sooner keeps the
    # offset as it is now (the turn is over by then); the turn is taken in full from
    # place_face_after_s + place_face_ramp_s, linearly in the time to contact between [live]
    place_face_after_s: 0.5
    # with place_heading stance or both, the time over which the share of the turn grows from
    # none to all (0 = at once) [live]
    place_face_ramp_s: 0.75
    # a contact expected up to this long after the horizon still puts the goal on the last step;
    # later contacts leave the prediction unconditioned [live]
    contact_slack_s: 0.5
    # a contact expected after the horizon (within contact_slack_s) puts the goal on the last step,
    # where the person is still on the way: the base's target there moves from the stance model's
    # stance at the contact towards the unconditioned prediction's base on that step (the network's,
    # with the path model's correction), the further the later the contact: none of the way at the
    # horizon, this share of it at the end of the slack (0 = the stance at the contact) [live]
    slack_path_base: 1.0
    # a contact expected after the horizon (within contact_slack_s) puts the goal on the last step,
    # though the later it is expected the likelier it comes after the horizon: the prediction goes
    # over to the unconditioned one (the network's, with the path model's base), none of the way for a
    # contact up to slack_release_after_s after the horizon, this share of it at the end of the slack
    # (0 = the solved prediction) [live]
    slack_release: 1.0
    # with slack_release, a contact expected up to this long after the horizon keeps the solved
    # prediction whole (the time to contact is off by a few tenths of a second there) [live]
    slack_release_after_s: 0.3
    # largest correction of the time-to-contact models by the person's own timing, learnt from the
    # contacts the object tracks showed so far (the mean miss per kind of contact against the models'
    # own target, the hand's arrival; 0 = off, the models' times as they are) [live]
    timing_max_s: 0.3
    # the person's timing correction is taken in full off a model time of at least this long and in
    # proportion to the time below it, none at the contact: there the models see the hand at the
    # object, and the whole shift would put the goal step where the hand cannot be yet (0 = in full at
    # every time) [live]
    timing_taper_s: 1.0
    # the person's timing correction is shrunk towards none as if this many more contacts had shown
    # no miss (how little one contact is trusted) [live]
    timing_prior: 2.0

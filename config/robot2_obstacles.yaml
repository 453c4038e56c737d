# Robot 2 of Fig. 6 (the prototype of Sec. V-B) on the sphere of Eq. 16, with obstacles: SI units.
# The shipped robot2_sphere.yaml and a scene (base frame F1, z down, along gravity):
# - probe: a ball hanging where the wrench-feasible q2 -> q3 path of robot2_sphere.yaml drives
#   cable 1 through it; the collision-aware planner goes round it, higher on the sphere;
# - lamp: a ball across the neck of the wrench-feasible lobe under alpha1 = -pi/2, so that
#   q4, inside that lobe, cannot be reached from q1, q2 or q3 (no_path);
# - floor and table: below everything the platform reaches (every pose keeps clear of them).
# Obstacles are listed as Nav2 lists its plugins; shape_msgs/SolidPrimitive conventions.
/**:
  ros__parameters:
    robot:
      name: robot2
      # A_i in F1 and B_i in F2, x y z per cable (Fig. 6, mm -> m)
      base_anchors: [-0.23162, -0.13618, 0.0,
                     0.23162, -0.13618, 0.0,
                     0.23374, -0.1325, 0.0,
                     0.00213, 0.26867, 0.0,
                     -0.00213, 0.26867, 0.0,
                     -0.23374, -0.1325, 0.0]
      platform_anchors: [0.0, -0.08915, 0.0,
                         0.0, -0.08915, 0.0,
                         0.07721, 0.04457, 0.0,
                         0.07721, 0.04457, 0.0,
                         -0.07721, 0.04457, 0.0,
                         -0.07721, 0.04457, 0.0]
    limits:
      length_min: 0.2
      length_max: 0.6
      tension_min: 0.1
      tension_max: 6.58
    wrench:
      # weight of 0.6 kg at P: 0.6 * 9.81 N along +z
      center: [0.0, 0.0, 5.886, 0.0, 0.0, 0.0]
      # the paper's E = 1e4 I with moments in N mm, i.e. 1e10 on the moments in SI
      matrix_diagonal: [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+10, 1.0e+10, 1.0e+10]
      load_point: [0.0, 0.0, 0.0]
    dynamics:
      # Sec. V-B: "The platform weight is of 0.6 kg, with its center of mass located in P"
      mass: 0.6
      center_of_mass: [0.0, 0.0, 0.0]
      # estimate (not in the paper): a uniform disc of radius 0.10 m (the anchors sit at 89 mm)
      # of 0.6 kg, I_xx = I_yy = m r^2 / 4, I_zz = m r^2 / 2, row-major in the platform frame
      inertia: [1.5e-3, 0.0, 0.0,
                0.0, 1.5e-3, 0.0,
                0.0, 0.0, 3.0e-3]
    trajectory:
      time_scaling: time_optimal
      # estimates (not in the paper): small servo winches, a 15 mm spool at about 60 rpm
      max_speed: 0.1
      max_acceleration: 0.5
    constraint:
      type: sphere
      sphere_center: [0.0, 0.0, 0.306]
      sphere_radius: 0.13
    queries:
      # (alpha1, alpha2) in rad
      q1: [0.55, 1.5707963267948966]
      q2: [0.55, 0.75]
      q3: [2.63, 0.75]
      q4: [-1.5707963267948966, 0.55]
    collision:
      cable_radius: 0.0005
      clearance: 0.002
      obstacles: [probe, lamp, floor, table]
      probe:
        type: sphere
        pose: [-0.069, -0.059, 0.105, 0.0, 0.0, 0.0, 1.0]
        radius: 0.02
      lamp:
        type: sphere
        pose: [-0.069, -0.146, 0.182, 0.0, 0.0, 0.0, 1.0]
        radius: 0.015
      floor:
        type: halfspace
        # a point of the plane; the normal points into free space (up, -z)
        pose: [0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0]
        normal: [0.0, 0.0, -1.0]
      table:
        type: box
        pose: [0.0, 0.0, 0.475, 0.0, 0.0, 0.0, 1.0]
        size: [0.4, 0.4, 0.05]
    planner:
      strategy: astar
      # r and epsilon in the planner's unitless metric (conditioned_manifold.py): 0.25 there
      # plays the role of the paper's 0.15 in its own variables (README, "The metric")
      chart_radius: 0.25
      epsilon: 0.25
      max_charts: 20000
      timeout: 60.0

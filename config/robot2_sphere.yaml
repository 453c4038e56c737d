# Robot 2 of Fig. 6 (the prototype of Sec. V-B) on the sphere of Eq. 16: SI units (m, N, N m, rad).
# Base frame F1: z points down, along gravity; the platform hangs below the base anchors.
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
    planner:
      strategy: astar
      # r and epsilon in the planner's unitless metric (conditioned_manifold.py): 0.25 there
      # plays the role of the paper's 0.15 in its own variables (README, "The metric")
      chart_radius: 0.25
      epsilon: 0.25
      max_charts: 20000
      timeout: 60.0

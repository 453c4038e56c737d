# Robot 1 of Fig. 6 on the slice of Sec. V-A (Bohigas et al.): SI units (m, N, N m, rad).
# Base frame F1: z points down, along gravity; the platform hangs below the base anchors.
/**:
  ros__parameters:
    robot:
      name: robot1
      # A_i in F1 and B_i in F2, x y z per cable (Fig. 6, mm -> m)
      base_anchors: [-0.2, -0.11547, 0.0,
                     0.2, -0.11547, 0.0,
                     0.2, -0.11547, 0.0,
                     0.0, 0.23094, 0.0,
                     0.0, 0.23094, 0.0,
                     -0.2, -0.11547, 0.0]
      platform_anchors: [0.0, -0.11547, 0.0,
                         0.0, -0.11547, 0.0,
                         0.1, 0.05774, 0.0,
                         0.1, 0.05774, 0.0,
                         -0.1, 0.05774, 0.0,
                         -0.1, 0.05774, 0.0]
    limits:
      length_min: 0.1
      length_max: 0.55
      tension_min: 0.05
      tension_max: 0.5
    wrench:
      # 1 N load at p_m, in F3 (parallel to F1, at p_m)
      center: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
      # the paper's E = 1e4 I with moments in N mm, i.e. 1e10 on the moments in SI
      matrix_diagonal: [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+10, 1.0e+10, 1.0e+10]
      load_point: [0.03, 0.014, -0.021]
    dynamics:
      # Sec. V-A: a load of 1 N at p_m, so its mass is 1 N / g and its centre of mass p_m
      mass: 0.10197
      center_of_mass: [0.03, 0.014, -0.021]
      # estimate (not in the paper): the load as a solid sphere of radius 10 mm, 2/5 m r^2
      inertia: [4.1e-6, 0.0, 0.0,
                0.0, 4.1e-6, 0.0,
                0.0, 0.0, 4.1e-6]
    trajectory:
      time_scaling: time_optimal
      # estimates (not in the paper; Robot 1 is not built): Robot 2's winch class
      max_speed: 0.1
      max_acceleration: 0.5
    constraint:
      type: slice
      position: [0.0, 0.0, 0.35]
      torsion: 0.5934119456780721  # 34 deg = 17 pi / 90
    queries:
      # (phi, theta) in rad
      q_s: [-2.3, 1.6]
      q_g: [1.7, 1.7]
      q_s_prime: [0.0, 0.0]
      q_s_second: [2.0, 0.0]
    planner:
      strategy: astar
      # r and epsilon in the planner's unitless metric (conditioned_manifold.py): 0.25 there
      # plays the role of the paper's 0.15 in its own variables (README, "The metric")
      chart_radius: 0.25
      epsilon: 0.25
      max_charts: 20000
      timeout: 60.0

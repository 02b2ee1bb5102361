<?xml version="1.0"?>
<!--
  Two-link planar arm of the paper's Section V ("Immersion and Invariance Adaptive
  Visual Servoing of Manipulators with Uncertain Dynamics"), whose parameter values
  the paper takes from its references [14], [11]:

    m1      = 9.5 kg         mass of link 1
    L1      = 0.25 m         length of link 1 (joint1 axis to joint2 axis)
    Lc1     = 0.2 m          joint1 axis to the centre of mass of link 1
    I1      = 4.3e-3 kg m^2  inertia of link 1 about its centre of mass (z axis)
    Me      = 5.0 kg         mass of link 2 (with its end effector)
    Lce     = 0.14 m         joint2 axis to the centre of mass of link 2
    delta_e = 0              angle of that centre of mass off the link-2 line
    Ie      = 6.1e-3 kg m^2  inertia of link 2 about its centre of mass (z axis)
    L2      = 0.16 m         joint2 axis to the end-effector point
    O1, O2  = -0.20, -0.20 m base position in the workspace frame

  The arm moves in a horizontal plane: both joint axes are vertical (z) and gravity
  (along -z) does no work, as in the paper.  With these values the paper's
  a1 = I1 + m1 Lc1^2 + Ie + Me Lce^2 + Me L1^2, a2 = Ie + Me Lce^2,
  a3 = Me L1 Lce cos(delta_e), a4 = Me L1 Lce sin(delta_e) = 0.

  The paper gives only the planar (izz) inertias.  ixx and iyy are not used by the
  planar motion; they are set equal to izz so that every inertia tensor is positive
  definite and satisfies the triangle inequality.  Joint limits, effort and velocity
  li
"""Type stubs of the `iivs` extension module (PyO3 bindings of the iivs Rust library).

Arrays are float64 NumPy arrays; any argument typed ArrayLike accepts what numpy.asarray does
(a list, a tuple, an array). Joint-space vectors have one entry per moving joint, in
Model.joint_names order (nq == nv: a continuous joint is one angle).
"""

import os
from typing import Any, Literal, Mapping, Sequence

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
Vector = npt.NDArray[np.float64]
Matrix = npt.NDArray[np.float64]
Frame = str | int
ReferenceFrame = Literal["local_world_aligned", "local", "world"]
Scenario = str | os.PathLike[str] | None

class UrdfError(ValueError):
    """A URDF that cannot become an iivs model (the message names the element)."""

class TaskError(ValueError):
    """A planar task that cannot be built or evaluated (not planar-projectable, singular...)."""

class ControllerError(RuntimeError):
    """A controller that cannot produce a command (not reset, time reversed, singular...)."""

class ScenarioError(ValueError):
    """A scenario that cannot be used (the message names the key)."""

class Model:
    """A fixed-base URDF manipulator: revolute, continuous and prismatic joints, fixed joints
    merged into their parent body."""

    @staticmethod
    def from_urdf(path: str | os.PathLike[str]) -> Model:
        """Loads a URDF file (FileNotFoundError if unreadable, UrdfError if unsupported)."""
    @staticmethod
    def from_urdf_string(text: str) -> Model:
        """Builds the model from URDF text."""
    @property
    def name(self) -> str: ...
    @property
    def nq(self) -> int:
        """Configuration coordinates: one per moving joint (== nv)."""
    @property
    def nv(self) -> int:
        """Degrees of freedom."""
    @property
    def joint_names(self) -> list[str]:
        """The moving joints in coordinate order (parents before children)."""
    @property
    def joint_kinds(self) -> list[str]:
        """Each joint's URDF type: "revolute", "continuous" or "prismatic"."""
    @property
    def frame_names(self) -> list[str]:
        """Every frame (one per URDF link), in index order."""
    @property
    def gravity(self) -> Vector:
        """Gravity in the world frame, default (0, 0, -9.81)."""
    @property
    def lower_limits(self) -> Vector: ...
    @property
    def upper_limits(self) -> Vector: ...
    @property
    def effort_limits(self) -> Vector: ...
    @property
    def velocity_limits(self) -> Vector: ...
    @property
    def warnings(self) -> list[str]:
        """Non-fatal findings of the URDF loader."""
    def joint_id(self, name: str) -> int:
        """Coordinate index of a moving joint (ValueError if none has that name)."""
    def frame_id(self, name: Frame) -> int:
        """Index of a frame (URDF link)."""
    def create_data(self) -> Data:
        """The buffers the algorithms write, for this model."""
    def with_gravity(self, gravity: ArrayLike) -> Model:
        """A copy with another gravity vector."""
    def with_scaled_links(self, scale: float | Mapping[str, float]) -> Model:
        """A copy with each link's mass and rotational inertia scaled (one factor, or a dict
        {link: factor})."""

class Data:
    """Scratch buffers of one model; the last results under Pinocchio's names."""

    @property
    def tau(self) -> Vector: ...
    @property
    def M(self) -> Matrix: ...
    @property
    def C(self) -> Matrix: ...
    @property
    def g(self) -> Vector: ...
    @property
    def nle(self) -> Vector: ...
    @property
    def ddq(self) -> Vector: ...
    @property
    def J(self) -> Matrix: ...
    @property
    def dJ(self) -> Matrix: ...
    @property
    def oMi(self) -> list[Matrix]:
        """World placements (4 x 4) of the joint frames after forward_kinematics."""
    @property
    def oMf(self) -> list[Matrix]:
        """World placements (4 x 4) of every frame after forward_kinematics."""

def rnea(model: Model, data: Data, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> Vector:
    """Inverse dynamics: tau = M(q) a + C(q, v) v + G(q)."""
def crba(model: Model, data: Data, q: ArrayLike) -> Matrix:
    """The mass matrix M(q), full and symmetric."""
def coriolis_matrix(model: Model, data: Data, q: ArrayLike, v: ArrayLike) -> Matrix:
    """C(q, v) with C v the Coriolis/centrifugal torque and dM/dt = C + C^T."""
def generalized_gravity(model: Model, data: Data, q: ArrayLike) -> Vector:
    """G(q)."""
def nonlinear_effects(model: Model, data: Data, q: ArrayLike, v: ArrayLike) -> Vector:
    """C(q, v) v + G(q)."""
def aba(model: Model, data: Data, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> Vector:
    """Forward dynamics: ddq with M ddq + C v + G = tau."""
def forward_kinematics(model: Model, data: Data, q: ArrayLike, v: ArrayLike | None = None) -> None:
    """Joint and frame placements at q (data.oMi, data.oMf); with v, the body twists too."""
def frame_placement(model: Model, data: Data, frame: Frame, q: ArrayLike | None = None) -> Matrix:
    """World placement (4 x 4 homogeneous) of a frame after forward_kinematics, or at q."""
def frame_jacobian(
    model: Model, data: Data, q: ArrayLike, frame: Frame,
    reference_frame: ReferenceFrame = "local_world_aligned",
) -> Matrix:
    """The 6 x nv frame Jacobian, rows [linear; angular]."""
def frame_jacobian_time_variation(
    model: Model, data: Data, q: ArrayLike, v: ArrayLike, frame: Frame,
    reference_frame: ReferenceFrame = "local_world_aligned",
) -> Matrix:
    """dJ/dt along (q, v), in the same reference frame as frame_jacobian."""

def rnea_batch(model: Model, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> Matrix:
    """rnea over (N, nv) states -> (N, nv); GIL released."""
def crba_batch(model: Model, q: ArrayLike) -> npt.NDArray[np.float64]:
    """crba over (N, nv) configurations -> (N, nv, nv); GIL released."""
def coriolis_matrix_batch(model: Model, q: ArrayLike, v: ArrayLike) -> npt.NDArray[np.float64]:
    """coriolis_matrix over (N, nv) states -> (N, nv, nv); GIL released."""
def generalized_gravity_batch(model: Model, q: ArrayLike) -> Matrix:
    """generalized_gravity over (N, nv) configurations -> (N, nv); GIL released."""
def nonlinear_effects_batch(model: Model, q: ArrayLike, v: ArrayLike) -> Matrix:
    """nonlinear_effects over (N, nv) states -> (N, nv); GIL released."""
def aba_batch(model: Model, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> Matrix:
    """aba over (N, nv) states -> (N, nv); GIL released."""
def frame_jacobian_batch(
    model: Model, q: ArrayLike, frame: Frame,
    reference_frame: ReferenceFrame = "local_world_aligned",
) -> npt.NDArray[np.float64]:
    """frame_jacobian over (N, nv) configurations -> (N, 6, nv); GIL released."""

class PlanarTask:
    """The planar task of the paper's (25): a link driven in a plane by two active joints,
    the other joints locked. With three or more active joints about parallel axes, the
    redundant task (issue 37): Khatib's task model through the dynamically consistent inverse."""

    def __init__(
        self, model: Model, link: str, active_joints: Sequence[str],
        locked: Mapping[str, float] | None = None,
        plane: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
        singularity_threshold: float = 1e-4,
        singularity_measure: Literal["smallest_singular_value", "determinant"] = "smallest_singular_value",
        marker: ArrayLike | None = None,
    ) -> None:
        """Two joints: the task of (25). Three or more: the redundant task (no marker, no
        "determinant" measure)."""
    @staticmethod
    def redundant(
        model: Model, link: str, active_joints: Sequence[str],
        locked: Mapping[str, float] | None = None,
        plane: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
        singularity_threshold: float = 1e-4,
    ) -> PlanarTask:
        """The redundant form for any k >= 2 joints, two included (then Lambda = H,
        Jbar = J^-1, N = 0)."""
    @property
    def k(self) -> int:
        """The number of active joints (the length of q)."""
    @property
    def is_redundant(self) -> bool:
        """Whether evaluate() gives Khatib's model (Lambda, Jbar, N) rather than (25)'s."""
    @property
    def active_joints(self) -> list[str]:
        """The active joints in the order of q (root first)."""
    @property
    def marker(self) -> list[float]:
        """The controlled point [x, y, z] in the end link's frame ([0, 0, 0]: its origin)."""
    @property
    def locked_joints(self) -> list[tuple[str, float]]: ...
    @property
    def end_link(self) -> str: ...
    @property
    def model(self) -> Model:
        """The reduced model of the active joints."""
    @property
    def plane(self) -> list[Vector]:
        """[origin, e1, e2] of the task plane, world coordinates."""
    def joint_range(self, i: int) -> tuple[float, float]: ...
    def full_configuration(self, q: ArrayLike) -> Vector:
        """The full model's q: locked joints at their angles, the active ones at q."""
    def position(self, q: ArrayLike) -> Vector:
        """y(q), the in-plane coordinates of the link."""
    def evaluate(self, q: ArrayLike, qd: ArrayLike) -> dict[str, Any]:
        """Two joints: y, yd, position, J, Jdot, J_inv, det_J, sigma_min, sigma_max, M, C, G
        and the Cartesian H = J^-T M J^-1, D = J^-T (C - M J^-1 dJ/dt) J^-1, W = J^-T G.
        Redundant (k joints): y, yd, position, J (2 x k), Jdot, sigma_min, sigma_max, M,
        M_inv, C, G, Lambda = (J M^-1 J^T)^-1, Jbar = M^-1 J^T Lambda (k x 2),
        N = I - Jbar J (k x k; torques project with N^T), mu = Jbar^T C qd - Lambda Jdot qd,
        p = Jbar^T G, D = Jbar^T (C - M Jbar Jdot) Jbar."""
    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Vector:
        """The plant's joint accelerations under torques tau."""
    def force_to_torque(self, q: ArrayLike, force: ArrayLike) -> Vector:
        """tau = J(q)^T F."""
    def inverse_kinematics(self, target: ArrayLike, seed: ArrayLike | None = None) -> Vector:
        """q within the limits with y(q) = target to 1e-9 (TaskError if out of reach); with
        three or more joints the solution nearest the seed (k angles, default zeros)."""

class Camera:
    """The uncalibrated camera of (1): y_c = K_p y + y_c0."""

    def __init__(self, kp: ArrayLike, yc0: ArrayLike | None = None) -> None: ...
    @staticmethod
    def from_rotation_and_discrepancy(phi: float, h: float) -> Camera:
        """K_p of (71): rotation phi, second axis scaled by h."""
    @property
    def kp(self) -> Matrix: ...
    @property
    def yc0(self) -> Vector: ...
    @property
    def theta_star(self) -> Vector:
        """theta* of (6): row-major vec of -K_p^-1."""
    def project(self, y: ArrayLike) -> Vector: ...
    def project_velocity(self, yd: ArrayLike) -> Vector: ...
    def unproject(self, y_c: ArrayLike) -> Vector: ...

class Measurement:
    """One sensor reading: time, the active joints' q and qd, and a camera frame if one
    arrived (y_c captured at stamp, default t)."""

    def __init__(
        self, t: float, q: ArrayLike, qd: ArrayLike, y_c: ArrayLike | None = None,
        stamp: float | None = None, image_velocity: ArrayLike | None = None,
    ) -> None: ...
    @property
    def t(self) -> float: ...
    @property
    def q(self) -> Vector: ...
    @property
    def qd(self) -> Vector: ...
    @property
    def y_c(self) -> Vector | None: ...
    @property
    def stamp(self) -> float | None: ...

class _Controller:
    def set_frame_options(self, *, latency_compensation: bool = False, gate: float = ...,
                          max_frame_age: float = ..., hold_bandwidth: float = 10.0) -> None:
        """Latency compensation, the frame gate and the stale-frame watchdog of update()."""
    def frame_options(self) -> dict[str, Any]:
        """The frame options as a dict."""
    def reset(self, measurement: Measurement) -> None:
        """Default state for this first reading (which must carry a frame)."""
    def update(self, measurement: Measurement) -> Vector:
        """One tick: advance to measurement.t, return the command to hold."""
    def diagnostics(self) -> dict[str, Any]:
        """What the last update computed (e_c, s, rho, force, command, theta_hat, ...)."""
    state: Vector
    """The controller's states (n_states numbers, in the order of state_names)."""
    def signals(self) -> dict[str, float]:
        """The named signals after the last update (name -> value, in signal_info's order)."""
    @property
    def signal_info(self) -> list[tuple[str, str, str]]:
        """The signals the controller lists: (name, unit, description) each."""
    @property
    def n_states(self) -> int:
        """The number of states the controller declares."""
    @property
    def state_names(self) -> list[str]:
        """The states' names, in the order of state."""
    @property
    def n_params(self) -> int: ...
    @property
    def command_kind(self) -> str: ...
    @property
    def task(self) -> PlanarTask: ...
    def set_update_substeps(self, n: int) -> None: ...

class CascadeController(_Controller):
    """Section IV's cascade (I&I servo, reference model, sliding-mode law): torques."""

    def __init__(
        self, task: PlanarTask, reference: Mapping[str, Any] | None = None, *,
        period: float | None = None, gamma: ArrayLike | None = None, lambda_f: float = 10.0,
        lambda_: float = 1.0, theta_hat0: ArrayLike | None = None, k_d: ArrayLike | None = None,
        epsilon: float = 1e-2,
        smoothing: Literal["boundary_layer", "tanh", "sign", "implicit"] = "boundary_layer",
        implicit_alpha: float = 1.0,
        rho: Literal["paper70", "derived"] = "paper70", m_bar: float = 20.0, k: float = 0.0,
        fraction: float = 0.3, k_r: float = 0.1, nominal: Literal["zero", "model"] = "zero",
        image_velocity: Literal["model", "frames", "sensor"] = "model", cutoff: float = 50.0,
        torque_limit: ArrayLike | None = None,
        inner: Literal["sliding_mode", "adaptive"] = "sliding_mode",
        adaptive: Mapping[str, Any] | None = None,
    ) -> None:
        """inner="adaptive": the Slotine-Li law on the task's base parameters, with k_d and
        `adaptive` (a scenario's [robust.adaptive] keys: gamma, projection, box_scale,
        box_floor, k_r, epsilon); its estimates are states of the controller."""
    @staticmethod
    def from_scenario(
        scenario: Scenario = None, overrides: Mapping[str, Any] | None = None
    ) -> CascadeController:
        """The controller simulate() would build from this scenario (not yet reset)."""
    @property
    def period(self) -> float | None: ...


class KinematicController(_Controller):
    """The kinematic I&I law (Sections II-A, VI): joint velocity set-points."""

    def __init__(
        self, task: PlanarTask, reference: Mapping[str, Any] | None = None, *,
        gamma: ArrayLike | None = None, lambda_f: float = 20.0,
        theta_hat0: ArrayLike | None = None, velocity_limit: ArrayLike | None = None,
        cartesian_unit: float = 1e-3, constant_jacobian: bool = False,
    ) -> None: ...
    @staticmethod
    def from_scenario(
        scenario: Scenario = None, overrides: Mapping[str, Any] | None = None
    ) -> KinematicController: ...


class VelocityLoopController(_Controller):
    """A kinematic law on a torque-driven robot: KinematicController's joint-velocity
    set-points through tau = K_v (qdot_cmd - qdot) + G-hat(q), K_v = velocity_bandwidth
    diag(M-hat(q(0))) (set by reset): torques. The scenarios' "kinematic_pd" and "ibvs"."""

    def __init__(
        self, task: PlanarTask, reference: Mapping[str, Any] | None = None, *,
        velocity_bandwidth: float = 50.0, gamma: ArrayLike | None = None,
        lambda_f: float = 20.0, theta_hat0: ArrayLike | None = None,
        velocity_limit: ArrayLike | None = None, cartesian_unit: float = 1e-3,
        constant_jacobian: bool = False,
    ) -> None: ...
    @staticmethod
    def from_scenario(
        scenario: Scenario = None, overrides: Mapping[str, Any] | None = None
    ) -> VelocityLoopController: ...
    @property
    def velocity_bandwidth(self) -> float: ...

class RedundantCascade:
    """The cascade on a redundant arm (issue 37): the I&I servo, the sliding-mode law on
    Khatib's task dynamics, tau = J^T F + N^T tau_0 with a null-space posture law. Continuous
    form: integrate the 16 states (initial_state, derivatives) with your plant, apply torque.
    Sampled form: reset once, then update once a tick (the implicit law with period)."""

    def __init__(
        self, task: PlanarTask, reference: Mapping[str, Any] | None = None, *,
        gamma: ArrayLike | None = None, lambda_f: float = 10.0, lambda_: float = 1.0,
        theta_hat0: ArrayLike | None = None, k_d: ArrayLike | None = None,
        epsilon: float = 1e-2,
        smoothing: Literal["boundary_layer", "tanh", "implicit"] = "boundary_layer",
        nominal: Literal["zero", "model"] = "model", fraction: float = 0.25, k_r: float = 0.1,
        rest: ArrayLike | None = None, posture_stiffness: float = 10.0,
        posture_damping: float = 2.0, limit_margin: float = 0.2, limit_gain: float = 50.0,
        period: float | None = None, implicit_alpha: float = 1.0,
    ) -> None:
        """task: a redundant PlanarTask (the nominal model); rest: default the middle of the
        joints' ranges; period (s): the sampled form's, required by smoothing="implicit"."""
    @staticmethod
    def from_scenario(
        scenario: Scenario = None, overrides: Mapping[str, Any] | None = None
    ) -> RedundantCascade:
        """The controller of a k-joint scenario (servo.form "cascade"), as simulate builds it."""
    @property
    def n_states(self) -> int:
        """16: y*_c, the I&I states, y_m, the image filter."""
    @property
    def task(self) -> PlanarTask: ...
    @property
    def rest(self) -> Vector:
        """The posture law's rest posture."""
    def initial_state(self, t: float, y_c: ArrayLike, y: ArrayLike) -> Vector:
        """The default state for the first image point y_c, the end link at y."""
    def derivatives(self, t: float, x: ArrayLike, y_c: ArrayLike) -> Vector:
        """dx/dt: (66), (4), (11), (43), (26)."""
    def torque(self, t: float, x: ArrayLike, q: ArrayLike, qd: ArrayLike, y_c: ArrayLike) -> Vector:
        """tau = J^T F + N^T tau_0 (k torques)."""
    def reset(self, t: float, q: ArrayLike, y_c: ArrayLike) -> None:
        """The sampled form's first reading: the default state for the first frame y_c."""
    def update(self, t: float, q: ArrayLike, qd: ArrayLike, y_c: ArrayLike | None = None,
               stamp: float | None = None) -> Vector:
        """One tick: the state advanced to t, the frame y_c (captured at stamp, default t) if
        one came, the k torques."""
    def set_frame_options(self, *, latency_compensation: bool = False, gate: float = ...,
                          max_frame_age: float = ..., hold_bandwidth: float = 10.0) -> None:
        """Latency compensation, the frame gate and the stale-frame watchdog of the sampled form."""
    def frame_options(self) -> dict[str, Any]:
        """The frame options as a dict."""
    def set_torque_limits(self, limits: ArrayLike) -> None:
        """The sampled form's torque limits: update() clips at them, with anti-windup."""
    def state(self) -> Vector:
        """The sampled form's 16 states."""
    def diagnostics(self) -> dict[str, Any]:
        """What the last torque() or update() computed: y, e_c, v_r, s, rho, force, tau0,
        null_torque, torque, sigma_min, lambda_min (of Lambda-hat)."""

class RedundantKinematic:
    """The kinematic law on a redundant velocity-controlled arm (issue 37): the I&I servo's
    task velocity v of (24) through the damped pseudo-inverse, plus null-space motion towards
    a rest posture, qd = J^T (J J^T + d^2 I)^-1 v + (I - J^+ J) qd_0. Continuous form:
    integrate the 16 states (initial_state, derivatives), command joint_velocity."""

    def __init__(
        self, task: PlanarTask, reference: Mapping[str, Any] | None = None, *,
        gamma: ArrayLike | None = None, lambda_f: float = 10.0,
        theta_hat0: ArrayLike | None = None, damping: float = 0.01,
        rest: ArrayLike | None = None, posture_stiffness: float = 1.0,
        limit_margin: float = 0.2, limit_gain: float = 5.0,
    ) -> None:
        """task: a redundant PlanarTask (the nominal model); damping: d (m/rad, >= 0); rest:
        default the middle of the joints' ranges; the posture gains in 1/s."""
    @staticmethod
    def from_scenario(
        scenario: Scenario = None, overrides: Mapping[str, Any] | None = None
    ) -> RedundantKinematic:
        """The law of a k-joint scenario (servo.form "kinematic"), as simulate builds it."""
    @property
    def n_states(self) -> int:
        """16: y*_c, the I&I states, y_m, the image filter."""
    @property
    def task(self) -> PlanarTask: ...
    def initial_state(self, t: float, y_c: ArrayLike) -> Vector:
        """The default state for the first image point y_c."""
    def derivatives(self, t: float, x: ArrayLike, y_c: ArrayLike) -> Vector:
        """dx/dt: (66), (4), (11), (13)."""
    def task_velocity(self, t: float, x: ArrayLike, y_c: ArrayLike) -> Vector:
        """v of (24)."""
    def joint_velocity(self, t: float, x: ArrayLike, q: ArrayLike, y_c: ArrayLike) -> Vector:
        """The joint-velocity command (k numbers)."""

def simulate(
    scenario: Scenario = None, overrides: Mapping[str, Any] | None = None
) -> tuple[dict[str, Any], dict[str, Vector]]:
    """Runs a scenario as `iivs simulate` does: (summary.json fields, trajectory.csv columns).
    scenario: None (Section V), a TOML file path, or TOML text, of two joints or of three or
    more (the k-joint path's summary and columns); overrides: the CLI's --set
    keys with Python values. GIL released while it runs."""

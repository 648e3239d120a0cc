"""Double-wishbone suspension with axial bushing compliance (thesis Ch. 4, App. C): an index-3 DAE.

Coordinates ``q = [alpha_uca, DX_uca, alpha_lca, DX_lca, theta, phi, psi]`` (rad, m, rad, m, rad,
rad, rad), three holonomic constraints (spindle upper joint = UCA outer ball joint), 4 DOF. The
inertia, constraint and generalized-force terms are generated symbolically by ``derive.py`` (see
there for the frame mapping: App. C's frame is ISO 8855 for the front-left corner, X forward,
Y outboard = left, Z up, all rotations right-handed). The switches ``appendix_c_kinetic_energy``,
``appendix_c_lateral_force`` and ``appendix_c_damper`` restore App. C where we depart from it
(derive.py lists the departures); the input ``Mz_contact`` is the road's moment about the contact
normal (the tire's aligning and turn-slip moment) and the output ``vy_contact`` the lateral velocity
of the contact point that the tire's slip angle needs.

Numerics. The DAE is reduced to index 1 (acceleration-level constraints, multipliers from the
KKT system) and integrated with the two-stage Rosenbrock-W method ROS2 (Verwer et al. 1999,
second order for any matrix W, here with gamma = 1 - 1/sqrt(2): L-stable, small error constant)
in fixed substeps of at most ``max_substep``. W is the Jacobian at the static design equilibrium
(computed once from the parameters; the motions are sub-millimetre), taken at the current state
only if the state leaves the neighbourhood of the design point. After every substep positions
and velocities are projected back onto the constraint manifold (Gauss-Newton, minimum-norm
corrections), so the residual stays at round-off level instead of drifting as in the thesis's
ode15s solution. At 1 ms substeps the steady 14 Hz tie-rod force near the lightly damped toe
resonance is within 0.5 % of a 0.1 ms solution, the same as TR-BDF2
(``fmus.common.integrate``) at a third of its cost (2 right-hand sides per substep, no Newton
iterations).

Static design equilibrium. With ``alpha_lca = 0``, ``DX_uca = DX_lca = 0`` and ``psi = 0`` the
three constraints give alpha_uca = 9.28 deg, theta = 14.76 deg, phi = -6.41 deg. The spring
free length, the bushing preloads and the tie-rod static force are solved (one linear 7x7
system with the three multipliers) so that this configuration is in equilibrium under
gravity and ``Fz_hub = Fz_static``. A vertical wheel load has a lever about the inclined
kingpin (-6.6 mm for a unit force), so the knuckle needs a static tie-rod force (-300 N,
compression, at 6.5 kN) for equilibrium: no choice of free lengths avoids it. In the vehicle
the right-hand tie rod puts the same force on the rack from the other side, so the rack feels
no static load. The contract outputs ``F_tierod`` and ``F_rack`` are therefore the tie-rod
force *relative to that balanced static preload* (zero at rest, Ktr times the length change
from the design length, tension positive); ``F_tierod_static`` reports the preload. This is
also the thesis's "bias in the tie rod force" (its 0.3482 m free length against the 0.3478 m
design length would give about -260 N). ``tr_length`` is used only with
``free_lengths_as_given``; then the printed free lengths are used, the rest
state is the equilibrium that results, and ``F_tierod`` is the full tie-rod force.

Parameters, their units and the parameter sets are described in ``parameters.py``.

The glue around the generated terms (design configuration, static preloads, the KKT solve, the
ROS2 substeps with their W matrix, the projection: ~300 lines) is written here and again in C
(``native/suspension_unit.c`` and ``suspension_setup.c``, 548 lines). It is numerics and control
flow, not equations: generating it would need a second description language with its own Python
and C printers, more code than the glue, and the native equality tests (1e-9 on the unit's
acceptance inputs and the integrated corner) hold the two together.
"""

from __future__ import annotations

import math

import numpy as np

from ..common.errors import InvalidValueError, StepFailedError
from ..common.unit import Inputs, UnitModel
from . import generated as gen
from .kinematics import coordinate_row, kkt_template, spindle_rotation
from .parameters import INPUTS, OUTPUTS, PARAMETERS, PSI, Q_NAMES, STATES

#: ROS2 diagonal coefficient 1 - 1/sqrt(2): L-stable, and a 4x smaller error constant than Verwer's
#: 1 + 1/sqrt(2) (which under-predicted the lightly damped toe resonance by 15 % at 1 ms).
ROS_GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
#: state distance from the design point beyond which W is re-evaluated at the current state
W_REFRESH_DISTANCE = 0.3  # rad or m; up to 14 deg of toe the design W changed results by 0.1 %
#: Residual below which the projection corrects nothing, near round-off so that the decision moves
#: no state by more (at 1e-13 m it parted two builds: docs/NATIVE_FMUS.md, "Same numbers as the Python").
PROJECTION_TOL = 1e-15  # m


class SuspensionModel(UnitModel):
    """Front-left double-wishbone corner of the 2004 F-150 (Cherian/Mangun model, App. C)."""

    MODEL_NAME = "Suspension"
    DESCRIPTION = "Double-wishbone suspension with axial bushing compliance and stiff tie rod (index-3 DAE)"
    PARAMETERS = PARAMETERS
    INPUTS = INPUTS
    OUTPUTS = OUTPUTS
    STATES = STATES
    DEFAULT_STEP = 1e-3
    DEFAULT_STOP = 2.0

    def __init__(self, parameters: dict | None = None) -> None:
        super().__init__(parameters)
        self._setup()

    # ---------------------------------------------------------------------------------------
    # set-up: design configuration, wheel inertia, static preloads, Newton matrix

    def check_parameters(self) -> None:
        p = self.p
        if not p.appendix_c_kinetic_energy and not p.M_ring < p.M_T:
            raise InvalidValueError("M_ring", p.M_ring, f"< M_T = {p.M_T:g} kg")
        tensor = np.array(
            [[p.Ixx_sp, p.Ixy_sp, p.Ixz_sp], [p.Ixy_sp, p.Iyy_sp, p.Iyz_sp], [p.Ixz_sp, p.Iyz_sp, p.Izz_sp]]
        )
        if np.linalg.eigvalsh(tensor).min() <= 0.0:
            raise InvalidValueError(
                "Ixy_sp", p.Ixy_sp, "such that the spindle inertia tensor is positive definite"
            )
        if math.hypot(p.SP_uj_x, p.SP_uj_y, p.SP_uj_z) <= 0.0:
            raise InvalidValueError("SP_uj_z", p.SP_uj_z, "nonzero (the kingpin needs two joints)")

    def _vec(self, name: str) -> np.ndarray:
        return np.array([getattr(self.p, f"{name}_{a}") for a in "xyz"])

    def _setup(self) -> None:
        p = self.p
        self._TR = self._vec("TR")
        self._kkt_buffer, self._rhs_buffer = kkt_template(p.lock_toe)
        self._CHM = self._vec("CHM")
        base = {n: getattr(p, n) for n in gen.P_NAMES if n in p.values}
        base.update(UA_x=p.UA_x, UA_y=p.UA_y, UA_z=p.UA_z, g=p.g)
        base.update(M_wheel=p.M_T - p.M_ring)
        base.update(Ksp=p.Ksp, Kuca=p.Kuca, Cuca=p.Cuca, Klca=p.Klca, Clca=p.Clca, Ktr=p.Ktr, Ctr=p.Ctr)
        # one damper form or the other (derive.py): axial along the strut, or App. C's vector form
        base.update(
            Csp=0.0 if p.appendix_c_damper else p.Csp, Csp_vector=p.Csp if p.appendix_c_damper else 0.0
        )
        base.update(CHM_x=p.CHM_x, CHM_y=p.CHM_y, CHM_z=p.CHM_z, TR_x=p.TR_x, TR_y=p.TR_y, TR_z=p.TR_z)
        # free lengths and preloads: provisional until the design equilibrium is solved
        self.spring_free, self.tr_free, self.bushing_preload = p.spring_free_length, p.tr_length, np.zeros(2)
        self._base = base
        # provisional P (the axle and contact point need the design rotation first)
        self._P = self._make_P(np.eye(3))
        q0 = self._solve_design()
        R0 = spindle_rotation(q0)
        self._P = self._make_P(R0)
        self.q_design = q0
        self.R_design = R0
        self._static_u = {
            "Fx_hub": 0.0,
            "Fz_hub": p.Fz_static,
            "Fy_contact": 0.0,
            "y_rack": 0.0,
            "vy_rack": 0.0,
            "Mz_contact": 0.0,
        }
        r_wc, _, _, _, r_tr, _, r_sm, _, _, _ = gen.points(q0, np.zeros(7), self._P)
        self.tr_design_length = float(np.linalg.norm(r_tr - self._TR))
        self.spring_design_length = float(np.linalg.norm(r_sm - self._CHM))
        if not p.free_lengths_as_given:
            self._solve_preloads(q0)
            self._P = self._make_P(R0)
            self._q_rest = q0
        else:
            self.tr_preload = 0.0
            self._q_rest = self.static_equilibrium(self._static_u, q0)
        r_wc, _, _, _, r_tr, _, _, _, _, _ = gen.points(self._q_rest, np.zeros(7), self._P)
        self._r_wc_rest = r_wc
        self._tr_rest_length = float(np.linalg.norm(r_tr - self._TR))
        self._ey_rest = float((r_tr - self._TR)[1] / self._tr_rest_length)
        # tie-rod force reported relative to the preload that the other side balances
        self.tr_reference_force = 0.0 if p.free_lengths_as_given else self.tr_preload
        x_rest = np.concatenate([self._q_rest, np.zeros(7)])
        self._x_rest = x_rest
        self._W_rest = self.jacobian(0.0, x_rest, self._static_u)
        self._lu_cache: dict[float, tuple] = {}

    def _make_P(self, R0: np.ndarray) -> np.ndarray:
        """Runtime parameter vector of the generated code (wheel assembly from the design rotation)."""
        p = self.p
        b = dict(self._base)
        axle = R0.T @ np.array([0.0, 1.0, 0.0])  # the wheel spins about global Y at the design point
        wf = self._vec("Wf")
        contact = wf + R0.T @ np.array([0.0, 0.0, -p.loaded_radius])
        kingpin = self._vec("SP_uj") / np.linalg.norm(self._vec("SP_uj"))
        if p.appendix_c_kinetic_energy:  # App. C's T: UCA, LCA and spindle only
            m_wheel, i_diam = 0.0, 0.0
        else:
            m_wheel = p.M_T - p.M_ring
            d2 = float(wf @ wf - (wf @ kingpin) ** 2)  # wheel centre distance^2 from the kingpin
            # diametral inertia of the wheel assembly such that its total inertia about the kingpin = It
            i_diam = (p.It - m_wheel * d2) / (1.0 - float(axle @ kingpin) ** 2)
            if i_diam <= 0.0:
                raise InvalidValueError(
                    "It", p.It, f"> {m_wheel * d2:.4g} kg.m2 (wheel mass x kingpin offset^2)"
                )
        tensor = np.array(
            [[p.Ixx_sp, p.Ixy_sp, p.Ixz_sp], [p.Ixy_sp, p.Iyy_sp, p.Iyz_sp], [p.Ixz_sp, p.Iyz_sp, p.Izz_sp]]
        ) + i_diam * (np.eye(3) - np.outer(axle, axle))
        self.wheel_diametral_inertia = i_diam
        b.update(SP_cp_x=contact[0], SP_cp_y=contact[1], SP_cp_z=contact[2])
        fy_point = wf if p.appendix_c_lateral_force else contact
        b.update(SP_fy_x=fy_point[0], SP_fy_y=fy_point[1], SP_fy_z=fy_point[2])
        b.update(axle_x=axle[0], axle_y=axle[1], axle_z=axle[2])
        b.update(
            Ib_xx=tensor[0, 0], Ib_yy=tensor[1, 1], Ib_zz=tensor[2, 2],
            Ib_xy=tensor[0, 1], Ib_xz=tensor[0, 2], Ib_yz=tensor[1, 2],
        )  # fmt: skip
        b.update(M_wheel=m_wheel)
        b.update(spring_free=self.spring_free, tr_free=self.tr_free)
        b.update(F_uca0=self.bushing_preload[0], F_lca0=self.bushing_preload[1])
        return np.array([float(b[n]) for n in gen.P_NAMES])

    def _solve_design(self) -> np.ndarray:
        """Solve the constraints for alpha_uca, theta, phi with alpha_lca = DX = psi = 0."""
        q = np.array([0.16, 0.0, 0.0, 0.0, 0.26, -0.11, 0.0])
        free = [0, 4, 5]
        for _ in range(50):
            c, A = gen.constraint_position(q, self._P)
            if np.max(np.abs(c)) < 1e-15:
                break
            q[free] -= np.linalg.solve(A[:, free], c)
        c, _ = gen.constraint_position(q, self._P)
        if not np.all(np.isfinite(q)) or np.max(np.abs(c)) > 1e-12:
            raise InvalidValueError("UA_ref_z", self.p.UA_ref_z, "a geometry whose joints can be assembled")
        return q

    def _force_directions(self, q: np.ndarray, y_rack: float) -> tuple:
        r_wc, J_wc, _, J_cp, r_tr, J_tr, r_sm, J_sm, _, _ = gen.points(q, np.zeros(7), self._P)
        d_sp = r_sm - self._CHM
        l_sp = float(np.linalg.norm(d_sp))
        d_tr = r_tr - (self._TR + np.array([0.0, y_rack, 0.0]))
        l_tr = float(np.linalg.norm(d_tr))
        return l_sp, (d_sp / l_sp) @ J_sm, l_tr, (d_tr / l_tr) @ J_tr, J_wc, J_cp

    def _solve_preloads(self, q0: np.ndarray) -> None:
        """Spring free length, bushing preloads, tie-rod static force making q0 an equilibrium."""
        u = self._static_u
        M, h, Qg = gen.dynamics_terms(q0, np.zeros(7), self._P)
        _, A = gen.constraint_position(q0, self._P)
        l_sp, dl_sp, l_tr, dl_tr, J_wc, J_cp = self._force_directions(q0, 0.0)
        Q_ext = Qg + J_wc.T @ np.array([u["Fx_hub"], 0.0, u["Fz_hub"]])
        e_u, e_l = np.zeros(7), np.zeros(7)
        e_u[1], e_l[3] = 1.0, 1.0
        # unknowns: spring tension, UCA and LCA bushing preload, tie-rod tension, 3 multipliers
        K = np.column_stack([-dl_sp, e_u, e_l, -dl_tr, A.T])
        sol = np.linalg.solve(K, -Q_ext)
        spring_tension, f_u, f_l, tr_tension = sol[:4]
        self.spring_free = l_sp - spring_tension / self.p.Ksp
        self.bushing_preload = np.array([f_u, f_l])
        self.tr_preload = float(tr_tension)
        self.tr_free = l_tr - tr_tension / self.p.Ktr

    def _static_residual(self, z: np.ndarray, u: Inputs, q_hold: float) -> np.ndarray:
        """Static equations (7 force balances with multipliers, 3 constraints) at z = [q, lambda]."""
        q, lam = z[:7], z[7:]
        _, rhs, A, _ = gen.rhs_terms(q, np.zeros(7), _input_tuple(u), self._P)
        c, _ = gen.constraint_position(q, self._P)
        res = rhs + A.T @ lam
        if self.p.lock_toe:
            res[PSI] = q[PSI] - q_hold  # psi held: its reaction is whatever it must be
        return np.concatenate([res, c])

    def static_equilibrium(self, u: Inputs, q_guess: np.ndarray | None = None) -> np.ndarray:
        """Static equilibrium coordinates under constant inputs ``u`` (Newton, finite-difference Jacobian)."""
        q_guess = self.q_design if q_guess is None else q_guess
        q_hold = float(q_guess[PSI])
        z = np.concatenate([q_guess, np.zeros(3)])
        for _ in range(60):
            r = self._static_residual(z, u, q_hold)
            J = np.empty((10, 10))
            for i in range(10):
                dz = np.zeros(10)
                dz[i] = 1e-7 * max(1.0, abs(z[i]))
                J[:, i] = (self._static_residual(z + dz, u, q_hold) - r) / dz[i]
            step = np.linalg.solve(J, r)
            z = z - step
            if np.max(np.abs(step[:7])) < 1e-13:
                return z[:7]
        raise InvalidValueError("tr_length", self.p.tr_length, "a free length with a static equilibrium")

    def accelerations(self, q: np.ndarray, qd: np.ndarray, u: Inputs) -> tuple[np.ndarray, np.ndarray]:
        """qdd and the constraint multipliers from the index-1 (KKT) system M qdd - A^T lambda = rhs."""
        return self._solve_kkt(*gen.kkt_system(q, qd, _input_tuple(u), self._P))

    def _solve_kkt(self, K: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.p.lock_toe:  # fourth constraint psi = const (gamma = 0), in the bordered buffer
            K4, b4 = self._kkt_buffer, self._rhs_buffer
            K4[:10, :10] = K
            b4[:10] = b
            K, b = K4, b4
        sol = np.linalg.solve(K, b)
        return sol[:7], sol[7:]

    def derivatives(self, t: float, x: np.ndarray, u: Inputs) -> np.ndarray:
        qdd, _ = self.accelerations(x[:7], x[7:], u)
        return np.concatenate([x[7:], qdd])

    def jacobian(self, t: float, x: np.ndarray, u: Inputs) -> np.ndarray:
        """Central-difference Jacobian of :meth:`derivatives` (the Newton matrix of the implicit stages)."""
        n = x.size
        J = np.empty((n, n))
        for i in range(n):
            hstep = 1e-7 * max(1.0, abs(x[i]))
            xp, xm = x.copy(), x.copy()
            xp[i] += hstep
            xm[i] -= hstep
            J[:, i] = (self.derivatives(t, xp, u) - self.derivatives(t, xm, u)) / (2 * hstep)
        return J

    # ---------------------------------------------------------------------------------------
    # FMU-facing methods

    def initial_state(self, t0: float, u: Inputs) -> np.ndarray:
        """The static design equilibrium (consistent: constraints and their derivatives are zero)."""
        return self._x_rest.copy()

    def project(self, x: np.ndarray) -> np.ndarray:
        """Put positions and velocities back on the constraint manifold (minimum-norm corrections).

        Gauss-Newton on c(q) = 0; from a residual below 1e-9 m one correction leaves ~1e-18 m
        (quadratic convergence), so the usual case costs one constraint evaluation.
        """
        q, qd = x[:7].copy(), x[7:].copy()
        lock = self.p.lock_toe
        for _ in range(8):
            c, A = gen.constraint_position(q, self._P)
            if lock:
                A = np.vstack([A, coordinate_row(PSI)])
                c = np.append(c, q[PSI] - self._q_rest[PSI])
            err = np.max(np.abs(c))
            if err < PROJECTION_TOL:
                break
            q -= A.T @ np.linalg.solve(A @ A.T, c)
            if err < 1e-9:
                break
        qd -= A.T @ np.linalg.solve(A @ A.T, A @ qd)
        return np.concatenate([q, qd])

    def _newton_matrix(self, h: float, t: float, x: np.ndarray, u: Inputs) -> tuple:
        """LU of I - gamma h W; W is the design-point Jacobian unless x is far from the design point."""
        from scipy.linalg import lu_factor

        if np.max(np.abs(x[:7] - self._q_rest)) < W_REFRESH_DISTANCE:
            lu = self._lu_cache.get(h)
            if lu is None:  # a pure function of the parameters and h: caching keeps x the whole state
                lu = lu_factor(np.eye(14) - ROS_GAMMA * h * self._W_rest)
                self._lu_cache = {h: lu} if len(self._lu_cache) > 8 else {**self._lu_cache, h: lu}
            return lu
        return lu_factor(np.eye(14) - ROS_GAMMA * h * self.jacobian(t, x, u))

    def step(self, t: float, x: np.ndarray, u: Inputs, dt: float) -> np.ndarray:
        """ROS2 (Rosenbrock-W) substeps of at most max_substep, each followed by the projection."""
        from scipy.linalg import lu_solve

        self.check_inputs(u)
        if dt <= 0.0:
            return np.array(x, dtype=float)
        n = max(1, math.ceil(dt / self.p.max_substep - 1e-9))
        h = dt / n
        x = np.array(x, dtype=float)
        for i in range(n):
            ti = t + i * h
            lu = self._newton_matrix(h, ti, x, u)
            k1 = lu_solve(lu, self.derivatives(ti, x, u), check_finite=False)
            k2 = lu_solve(lu, self.derivatives(ti + h, x + h * k1, u) - 2.0 * k1, check_finite=False)
            x = self.project(x + 1.5 * h * k1 + 0.5 * h * k2)
            if not np.all(np.isfinite(x)):
                raise StepFailedError(f"suspension state became non-finite at t = {ti + h:.6g} s")
        return x

    def outputs(self, t: float, x: np.ndarray, u: Inputs) -> dict[str, float]:
        q, qd = x[:7], x[7:]
        K, b, r_wc, J_wc, a_bias, toe, toe_grad, tension, e, spring_tension, c, v_cp = gen.output_terms(
            q, qd, _input_tuple(u), self._P
        )
        strut_force = -spring_tension[0]
        if self.p.appendix_c_damper:  # the vector damper's component along the strut
            _, _, _, _, _, _, r_sm, J_sm, _, _ = gen.points(q, qd, self._P)
            d_sp = r_sm - self._CHM
            strut_force -= self.p.Csp * float(d_sp @ (J_sm @ qd)) / float(np.linalg.norm(d_sp))
        qdd, _ = self._solve_kkt(K, b)
        v_wc = J_wc @ qd  # X and Z components
        a_wc = J_wc @ qdd + a_bias
        # the tie rod pulls the rack towards its outer joint: force on the rack = tension * e
        f_rack = tension[0] * e[1] - self.tr_reference_force * self._ey_rest
        out = {
            "x_hub": r_wc[0] - self._r_wc_rest[0],
            "z_hub": r_wc[2] - self._r_wc_rest[2],
            "vx_hub": v_wc[0],
            "vz_hub": v_wc[1],
            "ax_hub": a_wc[0],
            "az_hub": a_wc[1],
            "toe": toe[0],
            "toe_rate": toe_grad @ qd,
            "vy_contact": v_cp[1],
            "F_tierod": tension[0] - self.tr_reference_force,
            "F_rack": f_rack,
            "F_tierod_static": self.tr_reference_force,
            "F_spring": strut_force,
            "camber": q[4],
            "caster": q[5],
            "constraint_residual": math.sqrt(c @ c),
        }
        out.update(zip(Q_NAMES, q, strict=True))
        return {k: float(v) for k, v in out.items()}


def _input_tuple(u: Inputs) -> tuple[float, ...]:
    return (u["Fx_hub"], u["Fz_hub"], u["Fy_contact"], u["y_rack"], u["vy_rack"], u.get("Mz_contact", 0.0))

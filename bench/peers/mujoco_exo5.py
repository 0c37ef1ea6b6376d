"""PassiveExo5 as a MuJoCo model: the same chain with hinge and slide joints and joint springs, which is
exactly docs/MODEL.md §1's model, stepped under the same PI + feed-forward controller.

Each link i is two bodies on one line, in a frame whose x axis points along the link:
- body "l{i}a": the near rigid part, hinge joint phi_i about z at the link's first hinge A_i
  (stiffness c_hinge, springref phi_rest), a uniform rod of mass m_part with its centre at l/2;
- body "l{i}b": the far rigid part, slide joint xi_i along x, placed at B_i = A_i + l e_i, so that its
  origin is C_i = B_i + xi e_i (stiffness k_link, springref xi_rest), centre at C_i + l/2 e_i.
The next link's body sits at C_i + l e_i = A_{i+1}. Link 3 (swing thigh) is turned by pi about z (it
hangs down from the hip), link 5 (torso) starts at the hip like link 3. Gravity along -y, no contact, no
joint damping or armature, inertia about z = the centroidal inertia of the rod (the x, y inertias do not
enter a planar motion). The hinge torques go to qfrc_applied, held over each 1 ms communication step.
"""

from __future__ import annotations

import math
import time

from common import H, N_STEPS, NL, PARAMS, Controller

LINK_PARENT = (None, 0, 1, 2, 1)


def mjcf(params: dict = PARAMS, integrator: str = "RK4", timestep: float = H) -> str:
    p = params
    mf = p["mass_factor"]
    part_mass = [mf * m / 2 for m in p["m"]]
    inertia_c = [mf * i - mp * (l / 2) ** 2 for i, mp, l in zip(p["I_part"], part_mass, p["l_part"])]

    def link(i: int, children: str, euler: float = 0.0, pos: float = 0.0) -> str:
        l = p["l_part"][i]
        n = i + 1
        ic = inertia_c[i]
        rot = f' euler="0 0 {euler!r}"' if euler else ""
        return f"""
<body name="l{n}a" pos="{pos!r} 0 0"{rot}>
  <joint name="phi{n}" type="hinge" axis="0 0 1" stiffness="{p['c_hinge'][i]!r}" springref="{p['phi_rest'][i]!r}"
         damping="{p['d_hinge'][i]!r}"/>
  <inertial pos="{l / 2!r} 0 0" mass="{part_mass[i]!r}" diaginertia="{ic!r} {ic!r} {ic!r}"/>
  <body name="l{n}b" pos="{l!r} 0 0">
    <joint name="xi{n}" type="slide" axis="1 0 0" stiffness="{p['k_link'][i]!r}" springref="{p['xi_rest'][i]!r}"
           damping="{p['b_link'][i]!r}"/>
    <inertial pos="{l / 2!r} 0 0" mass="{part_mass[i]!r}" diaginertia="{ic!r} {ic!r} {ic!r}"/>
    {children}
  </body>
</body>"""

    lp = p["l_part"]
    l4 = link(3, "", pos=lp[2])
    l3 = link(2, l4, euler=math.pi, pos=lp[1])
    l5 = link(4, "", pos=lp[1])
    l2 = link(1, l3 + l5, pos=lp[0])
    l1 = link(0, l2, pos=0.0)
    return f"""<mujoco model="PassiveExo5">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep!r}" gravity="0 {-p['g']!r} 0" integrator="{integrator}">
    <flag contact="disable" frictionloss="disable" limit="disable"/>
  </option>
  <worldbody>{l1}
  </worldbody>
</mujoco>"""


class MujocoExo5:
    """A compiled model and its data; `run` does the phase."""

    def __init__(self, integrator: str = "RK4", substeps: int = 1, params: dict = PARAMS):
        import mujoco

        self.mj = mujoco
        self.substeps = substeps
        self.model = mujoco.MjModel.from_xml_string(mjcf(params, integrator, H / substeps))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qadr_phi = [m.jnt_qposadr[m.joint(f"phi{i + 1}").id] for i in range(NL)]
        self.qadr_xi = [m.jnt_qposadr[m.joint(f"xi{i + 1}").id] for i in range(NL)]
        self.dadr_phi = [m.jnt_dofadr[m.joint(f"phi{i + 1}").id] for i in range(NL)]
        self.dadr_xi = [m.jnt_dofadr[m.joint(f"xi{i + 1}").id] for i in range(NL)]

    def run(self, ff: dict, xi0, record: bool = True):
        """The phase; returns (phi at every communication point, stepping time in s)."""
        mj, m, d = self.mj, self.model, self.data
        mj.mj_resetData(m, d)
        for i in range(NL):
            d.qpos[self.qadr_phi[i]] = ff["phi_ref"][0][i]
            d.qpos[self.qadr_xi[i]] = xi0[i]
            d.qvel[self.dadr_phi[i]] = ff["dphi_ref"][0][i]
            d.qvel[self.dadr_xi[i]] = 0.0
        mj.mj_forward(m, d)
        ctl = Controller(ff)
        qpos, qvel, qfrc = d.qpos, d.qvel, d.qfrc_applied
        ap, ad = self.qadr_phi, self.dadr_phi
        n = self.substeps
        traj = []
        t0 = time.perf_counter()
        for k in range(N_STEPS):
            phi = [qpos[a] for a in ap]
            dphi = [qvel[a] for a in ad]
            if record:
                traj.append(phi)
            tau = ctl.torques(k, dphi)
            for i in range(NL):
                qfrc[ad[i]] = tau[i]
            mj.mj_step(m, d, nstep=n)
        elapsed = time.perf_counter() - t0
        traj.append([qpos[a] for a in ap])
        return traj, elapsed

    def stepping_only(self, xi0, ff: dict) -> float:
        """Time of the 360 x substeps mj_step calls alone, inputs held at the first feed-forward row
        (MuJoCo's own cost without the Python controller)."""
        mj, m, d = self.mj, self.model, self.data
        mj.mj_resetData(m, d)
        for i in range(NL):
            d.qpos[self.qadr_phi[i]] = ff["phi_ref"][0][i]
            d.qpos[self.qadr_xi[i]] = xi0[i]
            d.qfrc_applied[self.dadr_phi[i]] = ff["tau_ff"][0][i]
        t0 = time.perf_counter()
        mj.mj_step(m, d, nstep=N_STEPS * self.substeps)
        return time.perf_counter() - t0

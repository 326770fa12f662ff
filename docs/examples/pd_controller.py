"""A controller FMU of your own against the arm's interface, written in Python with pythonfmu:
a PD law on the joint angle alone, T = M11 (k_p (theta_ref - theta) - k_v theta_dot).

It reads two of the plant's outputs (theta, theta_dot) and writes the plant's input (torque);
the names are the whole interface, so flexarm.closed_loop (or any master connecting by name)
plugs it in place of ArmController. Build it with

    pythonfmu build -f docs/examples/pd_controller.py      # writes PDController.fmu here

(the FMU runs in a Python that has pythonfmu installed). See docs/user-guide.md."""
from pythonfmu import Fmi2Causality, Fmi2Variability, Fmi2Slave, Real


class PDController(Fmi2Slave):
    author = "flexarm-fmu contributors"
    description = "PD control of the flexible arm's joint angle (a worked example of the controller interface)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.theta = 0.0
        self.theta_dot = 0.0
        self.theta_ref = 1.5707963267948966
        self.torque = 0.0
        self.M11 = 2.241  # the rigid arm's inertia about the joint (J_h + J_payload + m_b L^2/3 + m_p L^2)
        self.k_p = 16.0
        self.k_v = 8.0
        self.register_variable(Real("theta", causality=Fmi2Causality.input))
        self.register_variable(Real("theta_dot", causality=Fmi2Causality.input))
        self.register_variable(Real("theta_ref", causality=Fmi2Causality.input))
        self.register_variable(Real("torque", causality=Fmi2Causality.output, getter=self.law))
        for name in ("M11", "k_p", "k_v"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))

    def law(self):
        # Direct feedthrough: the torque follows the inputs just set, as ArmController's does.
        return self.M11 * (self.k_p * (self.theta_ref - self.theta) - self.k_v * self.theta_dot)

    def do_step(self, current_time, step_size):
        return True  # no state: the law is evaluated when torque is read

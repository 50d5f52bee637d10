"""CasADi models of the spacecraft: quaternion algebra, kinematics, rigid-body and wheel
dynamics, disturbance torques, actuators, the assembled model, linearisation and code
generation. The environment enters as an input vector (the *environment sample*)."""

"""The vehicle and the water: kinematics, rigid-body and hydrodynamic terms, joints, currents
and disturbances (pure numpy; no MuJoCo).
"""

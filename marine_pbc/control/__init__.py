"""Control laws: the paper's IDA-PBC (39)-(40), the PID and backstepping baselines, the closed
loop that joins a controller to an allocator, and the paper's stability properties (pure
numpy; no MuJoCo).
"""

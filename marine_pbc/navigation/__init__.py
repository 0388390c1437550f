"""What the controller knows of the state: measurement models (pure numpy).
"""

"""Instrument characterisation: from recorded sensor data to model-file sources.

* :mod:`.allan` — overlapping Allan deviation of gyro rate samples, the IEEE Std 952
  noise-term fit (angle random walk, bias instability, rate random walk, rate ramp)
  and the ``[[sources]]`` entries those terms become in a model file.
"""

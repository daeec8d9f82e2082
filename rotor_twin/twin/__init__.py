"""The live twin without ROS: settings, the fixed-step core, the loop and its sink, model cache, health.

| module | what |
|---|---|
| ``settings`` | the parameter table and its validation |
| ``modes`` | the operating modes and controller choices (``Mode``, ``Controller``) |
| ``core`` | the fixed-step integration in integer-ns time (``TwinCore.advance``) |
| ``sim_inputs`` | on sim time: which /clock an input belongs to, the wind ramp between samples |
| ``build``, ``cache`` | the model, forecast table, core, health and loop, once (``build_loop``); a disk cache |
| ``health`` | the monitors (alarm, forecast, input, clock and loop health) behind one object |
| ``loop`` | the running twin (``LiveLoop``): inputs in, ticks, every policy, what it reports |
| ``sink`` | what the loop hands out (``LoopSink`` protocol) and twin/status's ``STATUS_FIELDS`` |
| ``estimation`` | the live estimator (``LiveEstimation``): samples checked, the filter a fixed lag behind |
| ``fatigue_hook`` | the online rainflow counter fed by every step of a tick (``TwinFatigue``) |
| ``controller_loop`` | controller_node's loop: the built-in controllers on topics, time passed in |
"""

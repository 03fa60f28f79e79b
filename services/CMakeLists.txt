add_subdirectory(physics)
add_subdirectory(expert)
add_subdirectory(camera)
add_subdirectory(snn_core)
add_subdirectory(snn_inference)
# The in-process harness runs the physics, expert, camera and snn_inference cores together.
add_subdirectory(harness)
add_subdirectory(snn_learner)
add_subdirectory(evaluator)
# The live viewer: a Foxglove WebSocket server for the running system.
add_subdirectory(viewer)
# The Python module: environments over the harness, the expert, the SNN, the evaluation's metrics.
add_subdirectory(python)
# The CLI links the other services' cores and the evaluator's runner.
add_subdirectory(cli)

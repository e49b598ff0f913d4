"""Forward kinematics: the method registry, the readable NumPy reference (the specification), the one
compiled driver (API, traces and timing study), the lean single call (:mod:`.lean`, ``trace=False``), the
batch API (:mod:`.batch`, ``forward_kinematics_batch``), the compiled certificate (:mod:`.certificate_kernel`)
and the cycle timer."""

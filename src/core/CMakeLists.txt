surfwrap_layer(surfwrap_core PUBLIC_LIBS glm::glm TBB::tbb Threads::Threads)
target_compile_definitions(surfwrap_core PUBLIC GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL)

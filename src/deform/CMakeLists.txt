surfwrap_layer(surfwrap_deform PUBLIC_LIBS surfwrap_core PRIVATE_LIBS TBB::tbb)

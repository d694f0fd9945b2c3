//! Hot-swappable shaders by path (filled in below).

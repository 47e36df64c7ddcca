//! Gmsh / VTK export (to be written).

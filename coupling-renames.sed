s|coupling::verify_openfoam\b|coupling::verify::openfoam|g
s|coupling::foam_persistent\b|coupling::backends::openfoam_persistent|g
s|coupling::openfoam\b|coupling::backends::openfoam_restart|g
s|coupling::mesh_file\b|coupling::mesh::file|g
s|coupling::foam\b|coupling::mesh::openfoam_format|g
s|coupling::gmsh\b|coupling::mesh::gmsh|g
s|coupling::cholesky\b|coupling::darcy::cholesky|g
s|coupling::special\b|coupling::verify::special|g

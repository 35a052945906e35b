// A 2 m x 2 m x 1 m block with a cylindrical tunnel of radius 0.35 m along z, meshed into
// tetrahedra (OpenCASCADE kernel), with a physical surface per side and one for the tunnel.
SetFactory("OpenCASCADE");
Box(1) = {-1, -1, 0, 2, 2, 1};
Cylinder(2) = {0, 0, 0, 0, 0, 1, 0.35};
BooleanDifference(3) = { Volume{1}; Delete; }{ Volume{2}; Delete; };
Mesh.CharacteristicLengthMax = 0.45;
e = 0.01;
Physical Surface("tunnel") = Surface In BoundingBox{-0.36, -0.36, -e, 0.36, 0.36, 1 + e};
Physical Surface("left") = Surface In BoundingBox{-1 - e, -1 - e, -e, -1 + e, 1 + e, 1 + e};
Physical Surface("right") = Surface In BoundingBox{1 - e, -1 - e, -e, 1 + e, 1 + e, 1 + e};
Physical Surface("bottom") = Surface In BoundingBox{-1 - e, -1 - e, -e, 1 + e, -1 + e, 1 + e};
Physical Surface("top") = Surface In BoundingBox{-1 - e, 1 - e, -e, 1 + e, 1 + e, 1 + e};
Physical Surface("back") = Surface In BoundingBox{-1 - e, -1 - e, -e, 1 + e, 1 + e, e};
Physical Surface("front") = Surface In BoundingBox{-1 - e, -1 - e, 1 - e, 1 + e, 1 + e, 1 + e};
Physical Volume("rock") = {3};

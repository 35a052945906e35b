// seepdem: the study's tunnel for Gmsh, the geometry of the blockMesh template openfoam-case/tunnel-study
// (openfoam-case/README.md): tunnel radius R0 = 10 mm centred at (50, 50) mm in the particles' coordinates,
// circular outer boundary R = 50 mm (the circle inscribed in the study's 100 mm square of rock). Metres.
// Patches as in the blockMesh case: tunnel, outer (and frontAndBack for the one-layer mesh).
//
// Plane mesh (default; seepdem reads it with `kind = "gmsh"`, thickness 1 m, the physical curves are the patches):
//   gmsh -2 -format msh22 tunnel-study.geo -o tunnel-study.msh        (or -format msh41)
// One cell layer z = 0..1 m, as tunnel.geo, for gmshToFoam (seepdem reads this file too):
//   gmsh -3 -format msh22 -setnumber layer 1 tunnel-study.geo -o tunnel-study.msh
//   gmshToFoam -case mycase tunnel-study.msh   (then set frontAndBack to `empty`, README)
DefineConstant[ layer = 0 ];
xc = 0.05; yc = 0.05;   // tunnel centre (m)
R0 = 0.01;              // tunnel radius (m)
R = 0.05;               // outer radius (m)
lc_t = 0.0008;          // element size at the tunnel wall (m): about 80 faces around it
lc_o = 0.004;           // at the outer circle: about 80 faces around it
Point(1) = {xc, yc, 0};
Point(2) = {xc + R0, yc, 0, lc_t};
Point(3) = {xc, yc + R0, 0, lc_t};
Point(4) = {xc - R0, yc, 0, lc_t};
Point(5) = {xc, yc - R0, 0, lc_t};
Circle(1) = {2, 1, 3};
Circle(2) = {3, 1, 4};
Circle(3) = {4, 1, 5};
Circle(4) = {5, 1, 2};
Point(6) = {xc + R, yc, 0, lc_o};
Point(7) = {xc, yc + R, 0, lc_o};
Point(8) = {xc - R, yc, 0, lc_o};
Point(9) = {xc, yc - R, 0, lc_o};
Circle(5) = {6, 1, 7};
Circle(6) = {7, 1, 8};
Circle(7) = {8, 1, 9};
Circle(8) = {9, 1, 6};
Curve Loop(1) = {5, 6, 7, 8};
Curve Loop(2) = {1, 2, 3, 4};
Plane Surface(1) = {1, 2};
Recombine Surface{1};
If (layer == 0)
  Physical Curve("tunnel") = {1, 2, 3, 4};
  Physical Curve("outer") = {5, 6, 7, 8};
  Physical Surface("domain") = {1};
Else
  // out[0]: the back surface, out[1]: the volume, then one side surface per boundary curve of Surface 1, in the
  // order of its curve loops (outer 5..8, then tunnel 1..4)
  out[] = Extrude {0, 0, 1} { Surface{1}; Layers{1}; Recombine; };
  Physical Surface("tunnel") = {out[6], out[7], out[8], out[9]};
  Physical Surface("outer") = {out[2], out[3], out[4], out[5]};
  Physical Surface("frontAndBack") = {1, out[0]};
  Physical Volume("domain") = {out[1]};
EndIf

// The 4 m square [-2,2]^2 with a tunnel of radius 0.5 m, as an OpenFOAM user makes a 2D case:
// the surface mesh extruded by one layer along z. Switches (gmsh -setnumber NAME VALUE):
//   quads   = 0: triangles, extruded into prisms, downwards from z = 0.1 to z = -0.2,
//                front and back as two physical surfaces "front" and "back";
//             1: recombined quadrilaterals, extruded into hexahedra, upwards from z = 0 to
//                z = 0.25, one physical surface "frontAndBack"; the left side has no physical
//                surface (it becomes `defaultFaces`);
//   extrude = 0: no extrusion: the plane 2D mesh of the same surface, physical curves instead
//                of physical surfaces (the reference the extruded mesh is compared with).
DefineConstant[ quads = 0, extrude = 1 ];
a = 2; r = 0.5; h = 0.8;
z0 = quads ? 0 : 0.1;
dz = quads ? 0.25 : -0.3;
Point(1) = {-a, -a, z0, h}; Point(2) = {a, -a, z0, h}; Point(3) = {a, a, z0, h}; Point(4) = {-a, a, z0, h};
Point(5) = {0, 0, z0, h}; Point(6) = {r, 0, z0, h/3}; Point(7) = {0, r, z0, h/3};
Point(8) = {-r, 0, z0, h/3}; Point(9) = {0, -r, z0, h/3};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Circle(5) = {6, 5, 7}; Circle(6) = {7, 5, 8}; Circle(7) = {8, 5, 9}; Circle(8) = {9, 5, 6};
Curve Loop(1) = {1, 2, 3, 4}; Curve Loop(2) = {5, 6, 7, 8};
Plane Surface(1) = {1, 2};
Mesh.Algorithm = 6;
If (quads)
  Recombine Surface{1};
EndIf
If (extrude)
  // out[0]: the opposite surface, out[1]: the volume, out[2..]: the sides, one per boundary curve
  out[] = Extrude {0, 0, dz} { Surface{1}; Layers{1}; Recombine; };
  If (quads)
    Physical Surface("frontAndBack") = {1, out[0]};
  Else
    Physical Surface("front") = {1};
    Physical Surface("back") = {out[0]};
  EndIf
  Physical Surface("bottom") = {out[2]};
  Physical Surface("right") = {out[3]};
  Physical Surface("top") = {out[4]};
  If (!quads)
    Physical Surface("left") = {out[5]};
  EndIf
  Physical Surface("tunnel") = {out[6], out[7], out[8], out[9]};
  Physical Volume("soil") = {out[1]};
Else
  Physical Curve("bottom") = {1}; Physical Curve("right") = {2}; Physical Curve("top") = {3};
  If (!quads)
    Physical Curve("left") = {4};
  EndIf
  Physical Curve("tunnel") = {5, 6, 7, 8};
  Physical Surface("soil") = {1};
EndIf

// square [-2,2]^2 with a circular tunnel of radius 0.5 at the origin; mixed tri/quad mesh
a = 2; r = 0.5; h = 0.5;
Point(1) = {-a, -a, 0, h}; Point(2) = {a, -a, 0, h}; Point(3) = {a, a, 0, h}; Point(4) = {-a, a, 0, h};
Point(5) = {0, 0, 0, h}; Point(6) = {r, 0, 0, h/3}; Point(7) = {0, r, 0, h/3}; Point(8) = {-r, 0, 0, h/3}; Point(9) = {0, -r, 0, h/3};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Circle(5) = {6, 5, 7}; Circle(6) = {7, 5, 8}; Circle(7) = {8, 5, 9}; Circle(8) = {9, 5, 6};
Curve Loop(1) = {1, 2, 3, 4}; Curve Loop(2) = {5, 6, 7, 8};
Plane Surface(1) = {1, 2};
Physical Curve("bottom") = {1}; Physical Curve("right") = {2}; Physical Curve("top") = {3}; Physical Curve("left") = {4};
Physical Curve("tunnel") = {5, 6, 7, 8};
Physical Surface("soil") = {1};
Mesh.RecombineAll = 1;
Mesh.Algorithm = 6;

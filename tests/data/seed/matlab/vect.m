function a=vect(A)
% computing vect A
a=1/2*[A(3,2)-A(2,3); A(1,3)-A(3,1); A(2,1)-A(1,2)];

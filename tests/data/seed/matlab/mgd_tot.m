function [p,Q,J]=mgd_tot(t)
% Direct kinematics
teta=t;

% D-H parameters
lu=[cos(-pi/2),cos(0), cos(pi/2), cos(-pi/2), cos(pi/2),cos(0) ];
u=[sin(-pi/2),sin(0), sin(pi/2), sin(-pi/2), sin(pi/2),sin(0) ];
a=[0.15, 0.770, 0.10, 0, 0, 0];
b=[0.525, 0, 0, 0.740, 0, 0.10];

% Transformation outil
beta=-25.2*pi/180;
Teffe_tool=[cos(beta), 0, -sin(beta), -0.0785;...
            0, 1, 0, 0; ...
            sin(beta), 0, cos(beta), 0.154;...
            0, 0, 0, 1];

A1=matrix( angle( teta(1), lu(1), u(1) ),membrure( teta(1),a(1),b(1) ) );
A2=matrix( angle( teta(2), lu(2), u(2) ),membrure( teta(2),a(2),b(2) ) );
A3=matrix( angle( teta(3), lu(3), u(3) ),membrure( teta(3),a(3),b(3) ) );
A4=matrix( angle( teta(4), lu(4), u(4) ),membrure( teta(4),a(4),b(4) ) );
A5=matrix( angle( teta(5), lu(5), u(5) ),membrure( teta(5),a(5),b(5) ) );
A6=matrix( angle( teta(6), lu(6), u(6) ),membrure( teta(6),a(6),b(6) ) );

Atot=A1*A2*A3*A4*A5*A6*Teffe_tool;

% on trouve la position et l'orientation de l'outil
p=Atot(1:3,4); Q=Atot(1:3,1:3);

% on construit la matrice jacobienne
% 1er- on definit le vecteur unitaire et les referentiels des vecteurs
% unitaire par rapport a la base
k=[0, 0, 1]';

Q11=A1(1:3,1:3);          Q12=Q11*A2(1:3,1:3);
Q13=Q12*A3(1:3,1:3);     Q14=Q13*A4(1:3,1:3);
Q15=Q14*A5(1:3,1:3);     Q16=Q15*A6(1:3,1:3);

e1=k;   e2=Q11*k; e3=Q12*k; e4=Q13*k; e5=Q14*k; e6=Q15*k;

% on trouve les rayons ri definit par rapport au referentiel precedent

r6=A6(1:3,4);
r5=A5(1:3,4)+Q15(1:3,1:3)*r6;
r4=A4(1:3,4)+Q14(1:3,1:3)*r5;
r3=A3(1:3,4)+Q13(1:3,1:3)*r4;
r2=A2(1:3,4)+Q12(1:3,1:3)*r3;
r1=A1(1:3,4)+Q11(1:3,1:3)*r2;

% on ramene tous ces rayons ri dans le meme referentiel de base

r1=r1;
r2=Q11*r2;
r3=Q12*r3;
r4=Q13*r4;
r5=Q14*r5;
r6=Q15*r6;

% on construit la matrice Jacobienne
J=zeros(6,6);
J(1:6,1)=[e1;cross(e1,r1)];          J(1:6,2)=[e2;cross(e2,r2)];
J(1:6,3)=[e3;cross(e3,r3)];          J(1:6,4)=[e4;cross(e4,r4)];
J(1:6,5)=[e5;cross(e5,r5)];          J(1:6,6)=[e6;cross(e6,r6)];

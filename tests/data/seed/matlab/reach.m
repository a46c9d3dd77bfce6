function [t, label]=reach(pf,Qf, t)

n=25; %nombre d`iterations
a= 0.75; %amortisseur
ep=1; %erreur positif
ee=10; %erreur d'orientation

[p,Q,J]=mgd_tot(t); %actual position, orientation and Jacobienne
e=Q(1:3, 3); %Unit vector along the line
P=eye(3)-e*e'; L =e*e'; % Plane and Line projectors

T=zeros(6,6);
%Options for the twist projector T
% option 1 % 2 orientation, 3 positions
% T(1:3,1:3)=P; T(4:6,4:6)=eye(3);
% option 2 % 3 orientation, 3 positions
T(1:3,1:3)=eye(3); T(4:6,4:6)=eye(3); % We are using this one
% % option 3 % 3 orientation, 2 positions
%T(1:3,1:3)=eye(3); T(4:6,4:6)=P;
% % option 4 % 2 orientation, 2 positions
% T(1:3,1:3)=P; T(4:6,4:6)=P;

tmax=[2.9671, 2.1817, 4.0143 ,3.4907, 2.4435, 7.8540]'; % max joint angles
%of the robot
tmin=-tmax; % minimal angles
tmean=1/2*(tmax +tmin); % medium angles
W=diag(tmax-tmin); % Weightning matrix
h=-W*(t'-tmean); % arbitrary vector

while(n>0 & ep>0.0001 & ee> 0.001)
% Repeat until solution found or task abandoned

    dp=a*(pf'-p) ; %Position error
    dq=a*Q*vect(Q'*Qf); %Orientation error
    dx=[dq;dp]; %Error twist
    dt=(pinv(J)*T)*dx + pinv(J)*(eye(6)-T)*J*h; % change in angles
    t=t+dt'; %Next angle
    [p,Q,J]=mgd_tot(t); %actual position
    ep=norm(pf'-p); %Position error real
    ee=asin(norm(Q*vect(Q'*Qf))); %Orientation error real
    n=n-1; % Decreasing n

end
label=1; % No reach error -> label=1

if n==0
    disp('reach error'); % In case there was a reach error
    label=0; % Label the error
end

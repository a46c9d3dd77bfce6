%TP2 MAIN FILE
%
%Author: Marie-Ange Janvier and Stefan Bracher
%Date: March 10th, 2006
%
% Transcribed for the deburr project from ANNEX A of the 2006 report
% (seeds/000_08d4f615cd68af00.txt). Algorithm unchanged. Changes, all marked
% "[transcription]": `points` may be preset by the caller, the full file is
% named full_path4_<points>.trj, and the plotting at the end is removed.
%

%-----simulation parameters-----
% [transcription] original: points=100; %number of intermediate steps
if ~exist('points', 'var')
points=100; %number of intermediate steps
end
dt=0.04; %robot steptime
turns=4; %number of turns around the block
%-----

% lets first determine a first point on the block
zpt= 0.3 + sqrt(0.25^2 -(-0.125 )^2 -(1.125 - 1)^2 );
%The z coordinate of a corner point
corner_sphere=[-0.125 1.125 zpt ]; % Corner point 1
r=0.25; xn= 0; yn= 1;zn= 0.3; % The Sphere parameters
n=[xn yn zn]; % The center of the sphere

%Cornerpoints and directions
pt1=[corner_sphere]; %Corner 1
direction1=[0 -1 0]; %To go from corner 1 to corner 2
pt2=pt1+0.25*direction1; %Corner 2
direction2=[1 0 0]; %To go from corner 2 to corner 3
pt3=pt2+0.25*direction2; %Corner 3
direction3=[0 1 0]; %To go from corner 3 to corner 4
pt4=pt3+0.25*direction3; %Corner 3
direction4=[-1 0 0]; %To go from corner 4 to corner 1

% Creating void matrices to fill data in
trj=[]; tot_pts=[];path_final=[]; real_pts=[];

for nt=1:turns % Loop to go around several times

% %%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%
%-----for pt1 to pt2-----
disp('Trying to get from point 1 to 2 now');

direction=direction1; % Direction to move on ground
nextdirection=-direction3; % Axis Orientation of the tool
pf=pt1; % First point on track

t=[1.8639 -0.70875 -3.381 -0.73032 1.8847 2.0493]; %The initial joint
%angles from TP1

step=(pt1(2)-pt2(2))/points; % Step length on ground

[trj1, label_all1]=path(points, step, pf, direction, nextdirection, n, t);
%Calculated the joint angles

trj1=[trj1,label_all1']; %Storing it
% %-----saving for pt1 to pt2-----
%
enregistre_trj(trj1(:,1:6), dt, 'simpt1_pt2.trj');% Save the partial track
%
%-----for pt2 to pt3-----
disp('Trying to get from point 2 to 3 now');
direction=direction2; % Direction to move on ground
nextdirection=-direction3; % Axis Orientation of the tool
pf=pt2; % First point on track
t=trj1(end,1:6); %The initial joint angles
%
step=(pt3(1)-pt2(1))/points; % Step length on ground
%
[trj2, label_all2]=path(points, step, pf, direction, nextdirection, n, t);
%Calculates the joint angles

trj2=[trj2,label_all2']; %Storing it
% %-----saving for pt2 to pt3-----
% % works well with 1000 points
enregistre_trj(trj2(:,1:6), dt, 'simpt2_pt3.trj'); % Save the partial track
%
% %-----for pt3 to pt4-----
disp('Trying to get from point 3 to 4 now');
direction=direction3; % Direction to move on ground
nextdirection=-direction3; % Axis Orientation of the tool
pf=pt3; % First point on track
t=trj2(end,1:6); %The initial joint angles
%
step=(pt4(2)-pt3(2))/points; % Step length on ground

%
[trj3, label_all3]=path(points, step, pf, direction, nextdirection, n, t);
%Calculated the joint angles

trj3=[trj3,label_all3']; %Storing it
% %-----saving for pt3 to pt4-----
% % works well with
enregistre_trj(trj3(:,1:6), dt, 'simpt3_pt4.trj'); % Save the partial track
%
% %-----for pt4 to pt1-----
disp('Trying to get from point 4 to 1 now');
direction=direction4; % Direction to move on ground
nextdirection=-direction3; % Axis Orientation of the tool
pf=pt4; % First point on track
t=trj3(end,1:6); %The initial joint angles
%
step=(pt4(1)-pt1(1))/points; % Step length on ground

%
[trj4, label_all4]=path(points, step, pf, direction, nextdirection, n, t);
%Calculated the joint angles

trj4=[trj4,label_all4']; %Storing it
% %-----saving for pt3 to pt4-----
% % works well with
enregistre_trj(trj4(:,1:6), dt, 'simpt4_pt1.trj'); % Save the partial track
%
% %-----for pt3 to pt4-----

%Merging the partial paths to one big file
if nt==1
trj_tot1(:,1:6)=[trj1(:,1:6);trj2(:,1:6); trj3(:,1:6); trj4(:,1:6)];
disp('turn 1 done');
elseif nt==2
trj_tot2(:,1:6)=[trj1(:,1:6);trj2(:,1:6); trj3(:,1:6); trj4(:,1:6)];
disp('turn 2 done');
elseif nt==3
trj_tot3(:,1:6)=[trj1(:,1:6);trj2(:,1:6); trj3(:,1:6); trj4(:,1:6)];
disp('turn 3 done');
elseif nt==4
trj_tot4(:,1:6)=[trj1(:,1:6);trj2(:,1:6); trj3(:,1:6); trj4(:,1:6)];
disp('turn 4 done');
end;

end;

path_final(:,1:6)=[trj_tot1(:,1:6);trj_tot2(:,1:6);trj_tot3(:,1:6);trj_tot4(:,1:6)];

% Figure of joint position with respect to time for projected approach

% path_final=[trj1(:,1:6); trj2(:,1:6); trj3(:,1:6); trj4(:,1:6)];

% [transcription] original: enregistre_trj(path_final, dt, 'full_path4_100.trj');
enregistre_trj(path_final, dt, sprintf('full_path4_%d.trj', points));
x=linspace(1,160, points*4*4);
% [transcription] plotting removed (needs a display):
% figure
% plot(x', path_final(:,1)); hold on;
% plot(x', path_final(:,2),'k--');
% plot(x', path_final(:,3),'');
% plot(x', path_final(:,4),'-');
% plot(x', path_final(:,5),'r-- ');
% plot(x', path_final(:,6),'g'); hold off;
% legend('Teta 1','Teta 2','Teta 3','Teta 4', 'Teta5', 'Teta6' );

% comparaison with real pts and trajectory pts of the robot
x=linspace(1,40,1000);

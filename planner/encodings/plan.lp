% plan.lp -- selection and ordering: the manipulations whose causal effects bring the goals back
% to normal, as a step-indexed procedure. Loaded together with influence.lp.
%
% Input   manip(E,Q)          value manipulable E moves quantity Q (either direction)
%         cost(E,X)           preference cost of moving E (a set point is cheaper than an override)
%         requires(E,C,Mo)    E can be moved only while controller C is in mode Mo
%         switch_cost(C,X)    C's mode can be switched, at cost X
%         mode_init(C,Mo)     C's mode now; mode_opt(C,Mo): the modes C has
%         cond(R,C,Mo)        rule R holds only while C is in mode Mo
%         goal(Q)             Q must end normal; cur(Q,D): Q's deviation now (observed or predicted)
%         protect(Q)          Q should not be disturbed
%         disabled(R)         rule R is broken by the diagnosed malfunction
%         excluded(E), hold(C), forced(E)   operator restrictions (assumptions below)
%         max_steps(K), horizon(H), arc/4, delay/2
% Assumptions (externals, set by the driver; unsat cores are taken over them)
%         goal_on(G)  broken(R)  excluded_on(E)  hold_on(C)  forced_on(E)
% Shown   act(E,Dr,T)         at step T move E in direction Dr (1 up, -1 down)
%         switch(C,Mo,T)      at step T switch C to mode Mo
%         enables(C,Mo,T,E)   the switch at T is the precondition of moving E
%         serves(E,G,N)       E counteracts goal G's deviation through a chain of N rules
%         side(E,Q,P,K)       E moves watched quantity Q in direction P (delay class K)
%         adverse(E,Q)        ... and that disturbs Q
%         rejected(E,Why)     why the candidate E is not part of the plan
%         why_blocked(R,Why)  why rule R does not hold
%         chain(E,Q,Sg,R,X,SgX,N)  rule R carries X (sign SgX) to Q (sign Sg), relative to E up

dir(1;-1).
step(1..K) :- max_steps(K).

#external goal_on(G) : goal(G), cur(G,D), D != 0. [free]
#external broken(R) : disabled(R). [free]
#external excluded_on(E) : excluded(E). [free]
#external hold_on(C) : hold(C). [free]
#external forced_on(E) : forced(E). [free]

deviating(G,D) :- goal(G), cur(G,D), D != 0.
watch(Q) :- protect(Q), not goal(Q).
watch(G) :- goal(G), cur(G,0).

% Only manipulables within the horizon upstream of a deviating goal are candidates.
near(G,G,0) :- deviating(G,_).
near(G,X,N+1) :- near(G,Y,N), arc(_,X,Y,_), horizon(H), N < H.
relevant(E) :- manip(E,Q), near(_,Q,_).
src(m(E),Q) :- relevant(E), manip(E,Q).

% --- steps and modes ---------------------------------------------------------------------
switchable(C) :- switch_cost(C,_), requires(E,C,_), relevant(E).
{ act(E,Dr,T) : relevant(E), dir(Dr) ; switch(C,Mo,T) : switchable(C), mode_opt(C,Mo) } 1 :- step(T).
used(T) :- act(_,_,T).
used(T) :- switch(_,_,T).
:- used(T), T > 1, not used(T-1).
:- act(E,_,T1), act(E,_,T2), T1 < T2.
:- act(E,_,_), excluded_on(E).
:- switch(C,_,_), hold_on(C).

mode(C,Mo,0) :- mode_init(C,Mo).
switched(C,T) :- switch(C,_,T).
mode(C,Mo,T) :- switch(C,Mo,T).
mode(C,Mo,T) :- mode(C,Mo,T-1), step(T), not switched(C,T).
:- switch(C,Mo,T), mode(C,Mo,T-1).
:- act(E,_,T), requires(E,C,Mo), not mode(C,Mo,T-1).
final(C,Mo) :- mode(C,Mo,K), max_steps(K).
enables(C,Mo,T,E) :- switch(C,Mo,T), act(E,_,T2), T < T2, requires(E,C,Mo).
:- switch(C,Mo,T), not enables(C,Mo,T,_).

% --- effects under the final modes ---------------------------------------------------------
fails(R) :- cond(R,C,Mo), not final(C,Mo).
use(m(E),R) :- relevant(E), reached(m(E),X), arc(R,X,_,_), not fails(R), not broken(R).

chosen(E) :- act(E,_,_).
serves(E,G,N) :- act(E,Dr,_), deviating(G,D), eff(m(E),G,Sg,N), not amb(m(E),G), Dr*Sg = -D.
covered(G) :- serves(_,G,_).
:- goal_on(G), not covered(G).
worsens(E,G) :- act(E,Dr,_), deviating(G,D), cls(m(E),G,Sg,K), K <= 1, not amb(m(E),G), Dr*Sg = D.
:- worsens(E,G), goal_on(G).
:- act(E,_,_), not serves(E,_,_).
:- forced_on(E), not chosen(E).

side(E,Q,Dr*Sg,K) :- act(E,Dr,_), watch(Q), cls(m(E),Q,Sg,K), not amb(m(E),Q).
adverse(E,Q) :- side(E,Q,P,K), K <= 1, cur(Q,C), P != -C.

#minimize { 1@5,E,Q : adverse(E,Q) }.
#minimize { 1@4,E : chosen(E) }.
#minimize { X@3,E : chosen(E), cost(E,X) ; X@3,C,T : switch(C,_,T), switch_cost(C,X) }.
#minimize { N@2,E,G : serves(E,G,N) }.

% --- contrastive reasons for every candidate left out -----------------------------------------
candidate(E) :- manip(E,_).
option(E,Dr,G,N) :- relevant(E), dir(Dr), deviating(G,D), eff(m(E),G,Sg,N), not amb(m(E),G), Dr*Sg = -D.
serving(E) :- option(E,_,_,_).
extra_cost(E,S) :- requires(E,C,Mo), not mode_init(C,Mo), switch_cost(C,S).
extra_cost(E,0) :- manip(E,_), not needs_switch(E).
needs_switch(E) :- requires(E,C,Mo), not mode_init(C,Mo).
total_cost(E,X+S) :- cost(E,X), extra_cost(E,S).
reached_goal(E,G) :- relevant(E), deviating(G,_), reached(m(E),G).
blocked_by(E,G,R) :- relevant(E), deviating(G,_), reached(m(E),X), arc(R,X,Y,_), near(G,Y,_),
                     not use(m(E),R), not reached_goal(E,G).
blocked(E,G) :- blocked_by(E,G,_).
left_out(E) :- candidate(E), not chosen(E).

rejected(E,not_needed) :- left_out(E), not deviating(_,_).
rejected(E,excluded) :- left_out(E), excluded_on(E).
rejected(E,no_path(G)) :- left_out(E), deviating(G,_), not reached_goal(E,G), not blocked(E,G).
rejected(E,blocked(G,R)) :- left_out(E), blocked_by(E,G,R).
rejected(E,ambiguous(G)) :- left_out(E), deviating(G,_), amb(m(E),G).
rejected(E,adverse(Q,P)) :- left_out(E), option(E,Dr,_,_), watch(Q), cls(m(E),Q,Sg,K), K <= 1,
                            not amb(m(E),Q), cur(Q,C), P = Dr*Sg, P != -C.
rejected(E,worsens(G)) :- left_out(E), option(E,Dr,_,_), deviating(G,D), cls(m(E),G,Sg,K), K <= 1,
                          not amb(m(E),G), Dr*Sg = D.
rejected(E,needs_mode(C,Mo)) :- left_out(E), serving(E), requires(E,C,Mo), not mode_init(C,Mo).
rejected(E,held(C)) :- left_out(E), serving(E), requires(E,C,Mo), not mode_init(C,Mo), hold_on(C).
rejected(E,costlier(E0,X,X0)) :- left_out(E), option(E,_,G,_), serves(E0,G,_),
                                 total_cost(E,X), total_cost(E0,X0), X > X0.
rejected(E,longer(G,N,E0,N0)) :- left_out(E), option(E,_,G,N), serves(E0,G,N0), N > N0.
rejected(E,covered(G,E0)) :- left_out(E), option(E,_,G,_), serves(E0,G,_).
why_blocked(R,broken) :- blocked_by(_,_,R), broken(R).
why_blocked(R,needs_mode(C,Mo)) :- blocked_by(_,_,R), cond(R,C,Mo), not final(C,Mo).
option_shown(E,Dr,G,N) :- left_out(E), option(E,Dr,G,N).

% --- explanation chains -----------------------------------------------------------------------
need(m(E),G,Sg) :- serves(E,G,_), eff(m(E),G,Sg,_).
need(m(E),Q,Sg) :- act(E,_,_), side(E,Q,_,_), eff(m(E),Q,Sg,_).
need(m(E),G,Sg) :- left_out(E), option(E,_,G,_), eff(m(E),G,Sg,_).
need(m(E),Q,Sg) :- rejected(E,adverse(Q,_)), eff(m(E),Q,Sg,_).
need(S,X,SgX) :- need(S,Q,Sg), via(S,Q,Sg,_,X,SgX,_).
chain(E,Q,Sg,R,X,SgX,N) :- need(m(E),Q,Sg), via(m(E),Q,Sg,R,X,SgX,N).

#show act/3.
#show switch/3.
#show enables/4.
#show serves/3.
#show side/4.
#show adverse/2.
#show rejected/2.
#show why_blocked/2.
#show option_shown/4.
#show chain/7.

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
%         one_sided(Q,P)      Q must not move in direction P (a one-sided constraint)
%         restriction(L)      L is an actuator limit or an equipment state (out of service, locked)
%         blocks(L,Q,D)       ... under which Q cannot move in direction D
%         unavailable(L,E)    ... under which E cannot be moved at all (its equipment is out)
%         state(L)            L is an equipment state (else an actuator at a limit)
%         disabled(R)         rule R is broken by the diagnosed malfunction
%         moved(E,D)          set point E reads off its normal value in direction D (it was moved)
%         excluded(E), hold(C), forced(E)   operator restrictions (assumptions below)
%         modes_given        the current modes mode_init/2 hold as facts (else mode_at/2 below)
%         max_steps(K), horizon(H), arc/4, delay/2
% Assumptions (externals, set by the driver; unsat cores are taken over them)
%         goal_on(G)  broken(R)  excluded_on(E)  hold_on(C)  forced_on(E)
%         limit_on(L)  the restriction L holds;  mode_at(C,Mo)  C is in mode Mo now
% Shown   act(E,Dr,T)         at step T move E in direction Dr (1 up, -1 down)
%         switch(C,Mo,T)      at step T switch C to mode Mo
%         enables(C,Mo,T,E)   the switch at T is the precondition of moving E
%         serves(E,G,N)       E counteracts goal G's deviation through a chain of N rules
%         side(E,Q,P,K)       E moves watched quantity Q in direction P (delay class K)
%         adverse(E,Q)        ... and that disturbs Q
%         reverting(E)        E is a moved set point put back towards normal (its side effects
%                             undo what moving it did: none is adverse, and it costs nothing)
%         routed(L,E)         restriction L is why E is left out (the plan routes around it)
%         rejected(E,Why)     why the candidate E is not part of the plan
%         why_blocked(R,Why)  why rule R does not hold
%         chain(E,Dr,Q,Sg,R,X,SgX,N)  rule R carries X (sign SgX) to Q (sign Sg), relative to E
%                             up, when E is moved Dr (for the directions the plan or a rejection
%                             shows)

dir(1;-1).
step(1..K) :- max_steps(K).

#external goal_on(G) : goal(G), cur(G,D), D != 0. [free]
#external broken(R) : disabled(R). [free]
#external excluded_on(E) : excluded(E). [free]
#external hold_on(C) : hold(C). [free]
#external forced_on(E) : forced(E). [free]
#external limit_on(L) : restriction(L). [free]
% modes_given: the current modes are facts (a plan is looked for; fewer choices to ground and
% search); without it they are assumptions, so that an unsat core can name them
#external mode_at(C,Mo) : mode_init(C,Mo), not modes_given. [free]
mode_at(C,Mo) :- mode_init(C,Mo), modes_given.

stuck(Q,D) :- blocks(L,Q,D), limit_on(L).

deviating(G,D) :- goal(G), cur(G,D), D != 0.
two_sided(Q) :- protect(Q), not goal(Q).
two_sided(G) :- goal(G), cur(G,0).
watch(Q) :- two_sided(Q).
watch(Q) :- one_sided(Q,_), not deviating(Q,_).

% Only manipulables within the horizon upstream of a deviating goal are candidates.
near(G,G,0) :- deviating(G,_).
near(G,X,N+1) :- near(G,Y,N), arc(_,X,Y,_), horizon(H), N < H.
relevant(E) :- manip(E,Q), near(_,Q,_).
% A push is followed per direction (m(E,1), m(E,-1)) only where it could run into a restriction
% (a quantity some restriction blocks lies downstream of the element's own); elsewhere both
% directions share one undirected source m(E,0) (the same effects: every sign here is relative
% to the source moving up), which halves the reach to ground. srcof(E,Dr,S): moving E in
% direction Dr is followed as source S.
directional(E) :- relevant(E), manip(E,Q), downstream(Q,X), blocks(_,X,_).
srcof(E,Dr,m(E,Dr)) :- directional(E), dir(Dr).
srcof(E,Dr,m(E,0)) :- relevant(E), dir(Dr), not directional(E).
src(S,Q) :- srcof(E,_,S), manip(E,Q).
srcdir(m(E,Dr),Dr) :- directional(E), dir(Dr).
% the same element followed as if nothing were at a limit (only to say what a limit blocks)
touches(E) :- stopped(m(E,_),_,_).
src(free(E),Q) :- touches(E), manip(E,Q).

% --- steps and modes ---------------------------------------------------------------------
switchable(C) :- switch_cost(C,_), requires(E,C,_), relevant(E).
{ act(E,Dr,T) : relevant(E), dir(Dr) ; switch(C,Mo,T) : switchable(C), mode_opt(C,Mo) } 1 :- step(T).
used(T) :- act(_,_,T).
used(T) :- switch(_,_,T).
:- used(T), T > 1, not used(T-1).
:- act(E,_,T1), act(E,_,T2), T1 < T2.
:- act(E,_,_), excluded_on(E).
out_of_use(E,L) :- unavailable(L,E), limit_on(L).
:- act(E,_,_), out_of_use(E,_).
:- switch(C,_,_), hold_on(C).

mode(C,Mo,0) :- mode_at(C,Mo).
% without the assumption of its current mode a controller may be in any of its modes
has_mode(C) :- mode_at(C,_).
1 { mode(C,Mo,0) : mode_opt(C,Mo) } 1 :- mode_init(C,_), not has_mode(C).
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
% The rules a push may use: those leaving a quantity within the horizon downstream of the
% element's own (down/3, computed from the graph alone, not from reach/5, so that the choice
% of modes does not make the reach recursive through use/2).
down(Q,Q,0) :- relevant(E), manip(E,Q).
down(Q,Y,N+1) :- down(Q,X,N), arc(_,X,Y,_), horizon(H), N < H.
downstream(Q,X) :- down(Q,X,_).
use(S,R) :- srcof(E,_,S), manip(E,Q), downstream(Q,X), arc(R,X,_,_), not fails(R), not broken(R).
use(free(E),R) :- touches(E), manip(E,Q), downstream(Q,X), arc(R,X,_,_), not fails(R),
                  not broken(R).

chosen(E) :- act(E,_,_).
serves(E,G,N) :- act(E,Dr,_), srcof(E,Dr,S), deviating(G,D), eff(S,G,Sg,N), not amb(S,G), Dr*Sg = -D.
covered(G) :- serves(_,G,_).
:- goal_on(G), not covered(G).
worsens(E,G) :- act(E,Dr,_), srcof(E,Dr,S), deviating(G,D), cls(S,G,Sg,K), K <= 1, not amb(S,G),
                Dr*Sg = D.
:- worsens(E,G), goal_on(G).
:- act(E,_,_), not serves(E,_,_).
:- forced_on(E), not chosen(E).

side(E,Q,Dr*Sg,K) :- act(E,Dr,_), srcof(E,Dr,S), watch(Q), cls(S,Q,Sg,K), not amb(S,Q).
reverting(E) :- act(E,Dr,_), moved(E,D), Dr = -D.
adverse(E,Q) :- side(E,Q,P,K), K <= 1, two_sided(Q), cur(Q,C), P != -C, not reverting(E).
adverse(E,Q) :- side(E,Q,P,K), K <= 1, one_sided(Q,P), not reverting(E).

#minimize { 1@5,E,Q : adverse(E,Q) }.
#minimize { 1@4,E : chosen(E) }.
#minimize { X@3,E : chosen(E), cost(E,X), not reverting(E) ;
            X@3,C,T : switch(C,_,T), switch_cost(C,X) }.
#minimize { N@2,E,G : serves(E,G,N) }.

#defined unavailable/2.
#defined moved/2.
#defined modes_given/0.
#defined state/1.
#defined one_sided/2.

% --- contrastive reasons for every candidate left out -----------------------------------------
candidate(E) :- manip(E,_).
option(E,Dr,G,N) :- srcof(E,Dr,S), deviating(G,D), eff(S,G,Sg,N), not amb(S,G), Dr*Sg = -D,
                    not out_of_use(E,_).
serving(E) :- option(E,_,_,_).
extra_cost(E,S) :- requires(E,C,Mo), not mode_init(C,Mo), switch_cost(C,S).
extra_cost(E,0) :- manip(E,_), not needs_switch(E).
needs_switch(E) :- requires(E,C,Mo), not mode_init(C,Mo).
total_cost(E,X+S) :- cost(E,X), extra_cost(E,S).
reached_goal(E,G) :- srcof(E,_,S), deviating(G,_), reached(S,G).
blocked_by(E,G,R) :- srcof(E,_,S), deviating(G,_), reached(S,X), arc(R,X,Y,_), near(G,Y,_),
                     not use(S,R), not reached_goal(E,G).
% moved Dr, E would counteract G if nothing were at a limit, but its push stops at X, which
% cannot move Dx under restriction L
would_serve(E,Dr,G) :- touches(E), dir(Dr), deviating(G,D), eff(free(E),G,Sg,_), not amb(free(E),G),
                       Dr*Sg = -D.
stops_at(E,Dr,G,X,Dr*Sx) :- would_serve(E,Dr,G), not option(E,Dr,G,_), stopped(m(E,Dr),X,Sx),
                            near(G,X,_).
blocked(E,G) :- blocked_by(E,G,_).
left_out(E) :- candidate(E), not chosen(E).

rejected(E,not_needed) :- left_out(E), not deviating(_,_).
rejected(E,excluded) :- left_out(E), excluded_on(E).
rejected(E,no_path(G)) :- left_out(E), deviating(G,_), not reached_goal(E,G), not blocked(E,G),
                          not stops_at(E,_,G,_,_).
rejected(E,at_limit(G,X,Dx,L)) :- left_out(E), stops_at(E,_,G,X,Dx), blocks(L,X,Dx), limit_on(L),
                                  not state(L).
rejected(E,out_of_service(G,X,L)) :- left_out(E), stops_at(E,_,G,X,Dx), blocks(L,X,Dx), limit_on(L),
                                     state(L), not out_of_use(E,_).
rejected(E,unavailable(L)) :- left_out(E), out_of_use(E,L).
routed(L,E) :- rejected(E,at_limit(_,_,_,L)).
routed(L,E) :- rejected(E,out_of_service(_,_,L)).
routed(L,E) :- rejected(E,unavailable(L)).
rejected(E,blocked(G,R)) :- left_out(E), blocked_by(E,G,R).
rejected(E,ambiguous(G)) :- left_out(E), deviating(G,_), srcof(E,1,S), amb(S,G).
rejected(E,adverse(Q,P)) :- left_out(E), option(E,Dr,_,_), srcof(E,Dr,S), two_sided(Q),
                            cls(S,Q,Sg,K), K <= 1, not amb(S,Q), cur(Q,C), P = Dr*Sg, P != -C.
rejected(E,adverse(Q,P)) :- left_out(E), option(E,Dr,_,_), srcof(E,Dr,S), one_sided(Q,P),
                            cls(S,Q,Sg,K), K <= 1, not amb(S,Q), P = Dr*Sg.
rejected(E,worsens(G)) :- left_out(E), option(E,Dr,_,_), srcof(E,Dr,S), deviating(G,D),
                          cls(S,G,Sg,K), K <= 1, not amb(S,G), Dr*Sg = D.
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
need(S,G,Sg) :- serves(E,G,_), act(E,Dr,_), srcof(E,Dr,S), eff(S,G,Sg,_).
need(S,Q,Sg) :- act(E,Dr,_), side(E,Q,_,_), srcof(E,Dr,S), eff(S,Q,Sg,_).
need(S,G,Sg) :- left_out(E), option(E,Dr,G,_), srcof(E,Dr,S), eff(S,G,Sg,_).
need(S,Q,Sg) :- rejected(E,adverse(Q,_)), option(E,Dr,_,_), srcof(E,Dr,S), eff(S,Q,Sg,_).
need(m(E,Dr),X,Sx) :- stops_at(E,Dr,_,X,_), stopped(m(E,Dr),X,Sx).
need(S,X,SgX) :- need(S,Q,Sg), via(S,Q,Sg,_,X,SgX,_).
% the chains of the directions an explanation shows (a shared source serves both)
shown_dir(E,Dr) :- act(E,Dr,_).
shown_dir(E,Dr) :- left_out(E), option(E,Dr,_,_).
shown_dir(E,Dr) :- stops_at(E,Dr,_,_,_).
chain(E,Dr,Q,Sg,R,X,SgX,N) :- shown_dir(E,Dr), srcof(E,Dr,S), need(S,Q,Sg), via(S,Q,Sg,R,X,SgX,N).

#show act/3.
#show switch/3.
#show enables/4.
#show serves/3.
#show side/4.
#show adverse/2.
#show reverting/1.
#show rejected/2.
#show routed/2.
#show stops_at/5.
#show why_blocked/2.
#show option_shown/4.
#show chain/8.

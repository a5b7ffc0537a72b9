% diagnose.lp -- abduction: the fewest known malfunctions whose causal effects explain every
% observed deviation. Loaded together with influence.lp.
%
% Input   malfunction(M,Q,D)  malfunction M moves root quantity Q in direction D (1 or -1)
%         disables(M,R)       rule R does not hold while M is present (a stuck valve)
%         obs(Q,D)            quantity Q (through its tag) is observed up 1, down -1, normal 0
%         mode(C,Mo)          controller C is currently in mode Mo
%         control_mode(C,Mo)  the mode in which C acts on its PV (its normal mode)
%         pv(C,Q)             C's measured variable is quantity Q
%         cond(R,C,Mo)        rule R holds only while C is in mode Mo
%         tagged(Q)           Q is read by a tag
%         mv(C,Q)             C's output is quantity Q
%         evident_depth(E)    an immediate or fast effect within E rules of a root must show
%         holds(M,Q)          M holds the reading of quantity Q at its last value (a held analyser)
%         frozen(Q)           Q's reading is frozen (flat while the plant moves)
%         max_causes(N), horizon(H), arc/4, delay/3
% Assumptions (externals, set by the driver; unsat cores are taken over them)
%         obs_on(Q,D)         the observation obs(Q,D) is asserted
%         frozen_on(Q)        the observation frozen(Q) is asserted
% Shown   cause(M,D)          M is diagnosed, its root moving D
%         explains(M,D,Q)     M's primary effect on Q matches the observed deviation
%         weak(M,D,Q)         Q's deviation is explained only by an undetermined effect of M
%         masked(M,D,Q)       M moves Q, but Q's controller holds it at its set point (normal)
%         contra(M,D,Q)       M predicts for Q something that was not observed
%         absent(M,D,Q)       ... a strong prediction of M that reads normal (also a contra)
%         chain(M,D,Q,P,R,X,PX,N)  rule R carries X (direction PX) to Q (direction P), depth N
%         predicts(M,D,Q,P)   M's primary effect on the tagged quantity Q is P
%         held_reading(M,Q)   M explains Q's frozen reading: it holds it (cause(M,0): a hold that
%                             moves nothing else)

#defined mv/2.
#defined evident_depth/1.
#defined holds/2.
#defined frozen/1.

% Only malfunctions whose root lies within the horizon upstream of a deviation are candidates.
near(Q,0) :- obs(Q,D), D != 0.
near(X,N+1) :- near(Y,N), arc(_,X,Y,_), horizon(H), N < H.
candidate(M,D) :- malfunction(M,Q,D), near(Q,_).
% a malfunction that holds a reading seen frozen is a candidate as a plain hold (direction 0:
% no source, so it predicts nothing; its root's other effects are not expected to show)
candidate(M,0) :- holds(M,Q), frozen(Q).
% Both directions of a malfunction share one source c(M) (its root moving up: every sign here is
% relative to that), so a malfunction that can push its root either way is followed once.
src(c(M),Q) :- candidate(M,D), malfunction(M,Q,D).

fails(R) :- cond(R,C,Mo), not mode(C,Mo).
use(c(M),R) :- reached(c(M),X), arc(R,X,_,_), not fails(R), not disables(M,R).

pred(M,D,Q,D*Sg) :- candidate(M,D), D != 0, eff(c(M),Q,Sg,_), not amb(c(M),Q).
pred_class(M,D,Q,D*Sg,K) :- candidate(M,D), D != 0, cls(c(M),Q,Sg,K), not amb(c(M),Q).
open(M,D,Q) :- candidate(M,D), D != 0, amb(c(M),Q).

#external obs_on(Q,D) : obs(Q,D). [free]
#external frozen_on(Q) : frozen(Q). [free]

{ cause(M,D) : candidate(M,D) }.
:- cause(M,1), cause(M,-1).
:- cause(M,0), cause(M,D), D != 0.
:- max_causes(N), #count { M,D : cause(M,D) } > N.

explains(M,D,Q) :- cause(M,D), obs_on(Q,O), O != 0, pred(M,D,Q,O).
firm(Q) :- explains(_,_,Q).
weak(M,D,Q) :- cause(M,D), obs_on(Q,O), O != 0, open(M,D,Q), not firm(Q).
explained(Q) :- firm(Q).
explained(Q) :- weak(_,_,Q).
% A frozen reading that some known malfunction holds must be explained by one (a frozen reading
% no malfunction of the base holds is left unexplained: the base has nothing to say about it);
% its deviation, if any, is then the held value's, not the plant's.
held_reading(M,Q) :- cause(M,_), holds(M,Q), frozen_on(Q).
frozen_held(Q) :- held_reading(_,Q).
holdable(Q) :- holds(_,Q).
:- frozen_on(Q), holdable(Q), not frozen_held(Q).
explained(Q) :- frozen_held(Q).
:- obs_on(Q,O), O != 0, not explained(Q).

% A controller in its control mode holds its PV at the set point: a predicted deviation of the
% PV may show only in the controller's output (compensatory response).
% The compensation shows in the output: a PV held normal while its controller's output is
% observed normal too was not held, it did not move (absent/3 below).
maskable(Q) :- pv(C,Q), control_mode(C,Mo), mode(C,Mo).
unmoved_output(Q) :- pv(C,Q), mv(C,QM), obs_on(QM,0).
masked(M,D,Q) :- cause(M,D), obs_on(Q,0), pred(M,D,Q,P), P != 0, maskable(Q), not absent(M,D,Q).
% Effects carried through a PV its controller holds normal are not expected to show (the
% controller absorbs them there); held/3 follows the chosen chain (via/7).
held(c(M),Q,Sg) :- via(c(M),Q,Sg,_,X,_,_), maskable(X), obs_on(X,0),
                   not unmoved_output(X).
held(S,Q,Sg) :- via(S,Q,Sg,_,X,SgX,_), held(S,X,SgX).
strong(M,D,Q,D*Sg) :- candidate(M,D), D != 0, eff(c(M),Q,Sg,N), evident_depth(E), N <= E,
                      not amb(c(M),Q), cls(c(M),Q,Sg,K), K <= 1, not held(c(M),Q,Sg).
% A strong prediction (an immediate or fast effect within evident_depth rules of the root, not
% held on the way) that did not show: the tag is not held by a controller, or it is, but that
% controller's output did not move either.
absent(M,D,Q) :- cause(M,D), obs_on(Q,0), strong(M,D,Q,P), P != 0, not maskable(Q).
absent(M,D,Q) :- cause(M,D), obs_on(Q,0), strong(M,D,Q,P), P != 0, maskable(Q), unmoved_output(Q).
% Contradictions: an immediate effect that did not show, or an effect of the opposite sign
% that should have shown by now (immediate or fast).
contra(M,D,Q) :- cause(M,D), obs_on(Q,0), pred_class(M,D,Q,P,0), P != 0, not maskable(Q).
contra(M,D,Q) :- absent(M,D,Q).
contra(M,D,Q) :- cause(M,D), obs_on(Q,O), O != 0, pred_class(M,D,Q,P,K), K <= 1, P = -O.

#minimize { 1@3,M,D : cause(M,D) }.
#minimize { 1@2,M,D,Q : contra(M,D,Q) }.
#minimize { 1@1,M,D,Q : masked(M,D,Q) ; 1@1,M,D,Q : weak(M,D,Q) }.

% Explanation chains: from each explained, masked or contradicted quantity back to the root.
need(c(M),Q,O*D) :- explains(M,D,Q), obs_on(Q,O).
need(c(M),Q,O*D) :- weak(M,D,Q), obs_on(Q,O).
need(c(M),Q,P*D) :- masked(M,D,Q), pred(M,D,Q,P).
need(c(M),Q,P*D) :- contra(M,D,Q), pred(M,D,Q,P).
need(S,X,SgX) :- need(S,Q,Sg), via(S,Q,Sg,_,X,SgX,_).

chain(M,D,Q,Sg*D,R,X,SgX*D,N) :- cause(M,D), D != 0, need(c(M),Q,Sg), via(c(M),Q,Sg,R,X,SgX,N).
predicts(M,D,Q,P) :- cause(M,D), pred(M,D,Q,P), tagged(Q).

#show cause/2.
#show explains/3.
#show weak/3.
#show masked/3.
#show contra/3.
#show absent/3.
#show chain/8.
#show predicts/4.
#show held_reading/2.

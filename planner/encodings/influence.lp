% influence.lp -- signed causal reach along the knowledge base's rules, bounded by horizon/1.
%
% A source S (a candidate malfunction or a manipulation) starts at quantity Q with sign +1.
% Following a rule multiplies the sign by the rule's sign. The primary effect on a quantity is
% the sign that arrives over the shortest rule chains (shortest walks are simple paths, so a
% controller's feedback never reverses the direct effect); if both signs arrive at that
% distance the effect is undetermined (amb/2).
%
% Input   src(S,Q)           source S starts at quantity Q
%         arc(R,X,Y,Sg)      rule R: X up moves Y up (Sg = 1) or down (Sg = -1), and vice versa
%         delay(R,K)         delay class of rule R: 0 immediate, 1 fast, 2 slow
%         use(S,R)           rule R holds for source S (defined by the including encoding)
%         horizon(H)         longest rule chain followed
%         srcdir(S,Dr)       source S is moved in direction Dr (optional: sources without one
%                            are followed as if nothing were at a limit)
%         stuck(X,D)         X cannot move in direction D (an actuator at its limit, equipment
%                            out of service or locked; defined by the including encoding)
% Output  reached(S,Q)       Q is reached from S within the horizon
%         eff(S,Q,Sg,N)      primary effect on Q has sign Sg at distance N (rules)
%         amb(S,Q)           both signs arrive at the shortest distance
%         cls(S,Q,Sg,K)      fastest delay class (max over a path) among shortest paths of sign Sg
%         via(S,Q,Sg,R,X,SgX,N)  the last rule R (from X with sign SgX) of the shortest chain
%                            chosen to explain sign Sg at Q; the smallest rule id wins ties

#defined srcdir/2.
#defined stuck/2.

% A push that would move a stuck quantity further into its limit stops there (halt/3: the
% sign relative to the source moving up, as everywhere here).
halt(S,X,D*Dr) :- srcdir(S,Dr), stuck(X,D).

reach(S,Q,1,0,0) :- src(S,Q).
reach(S,Y,Sg*Sa,N+1,(K+Ka+|K-Ka|)/2) :-
    reach(S,X,Sg,N,K), not halt(S,X,Sg), arc(R,X,Y,Sa), use(S,R), delay(R,Ka), horizon(H), N < H.
stopped(S,X,Sg) :- reach(S,X,Sg,_,_), halt(S,X,Sg).
reached(S,Q) :- reach(S,Q,_,_,_).

seen_before(S,Q,N+1) :- reach(S,Q,_,N,_), horizon(H), N < H.
seen_before(S,Q,N+1) :- seen_before(S,Q,N), horizon(H), N < H.
first(S,Q,N) :- reach(S,Q,_,N,_), not seen_before(S,Q,N).

eff(S,Q,Sg,N) :- first(S,Q,N), reach(S,Q,Sg,N,_).
amb(S,Q) :- eff(S,Q,1,_), eff(S,Q,-1,_).

slower(S,Q,Sg,K) :- first(S,Q,N), reach(S,Q,Sg,N,K), reach(S,Q,Sg,N,K2), K2 < K.
cls(S,Q,Sg,K) :- first(S,Q,N), reach(S,Q,Sg,N,K), not slower(S,Q,Sg,K).

via_option(S,Q,Sg,R,X,SgX,N) :-
    eff(S,Q,Sg,N), N > 0, arc(R,X,Q,Sa), use(S,R), eff(S,X,SgX,N-1), SgX*Sa = Sg.
via_beaten(S,Q,Sg,R) :- via_option(S,Q,Sg,R,_,_,_), via_option(S,Q,Sg,R2,_,_,_), R2 < R.
via(S,Q,Sg,R,X,SgX,N) :- via_option(S,Q,Sg,R,X,SgX,N), not via_beaten(S,Q,Sg,R).

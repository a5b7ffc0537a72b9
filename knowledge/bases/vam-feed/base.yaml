# Knowledge base of the VAM raw-material feed section (V130, PC130 -> PCV101, LC130 -> LCV130).
# Format: docs/knowledge-and-planner.md; schema: knowledge/schema/knowledge-base.schema.json.
format_version: 2
name: vam-feed
title: VAM raw-material feed section (vaporizer V130)
version: "1.0.0"
description: >
  Qualitative causal knowledge of the vaporizer V130 with its pressure loop PC130 on the fresh
  ethylene feed and its level loop LC130 on the acetic acid feed, paired with the simulator
  model "vam-feed-section".
paired_simulator: vam-feed-section
planner:
  max_path_length: 12
  max_steps: 4
  max_causes: 2
  timeout_s: 10

documents:
  - id: manual
    title: "VAM raw-material feed section: operating manual"
    path: docs/operating-manual.md
  - id: seed
    title: "Kubosawa, Onishi & Tsuruoka (SICE 2018), plant knowledge examples"
    path: docs/seed-knowledge.md

elements:
  - {id: C2H4-FEED, kind: feed, description: fresh ethylene supply header, tags: [FEED.C2H4.P]}
  - {id: PCV101, kind: valve, description: fresh ethylene pressure control valve, tags: [PCV101.POS]}
  - {id: FI101, kind: sensor, description: fresh ethylene flowmeter, tags: [FI101.PV]}
  - {id: PC130, kind: controller, description: V130 pressure controller, tags: [PC130.PV, PC130.SV, PC130.MV]}
  - {id: V130, kind: vessel, description: vaporizer, tags: [V130.P]}
  - {id: REACTOR, kind: unit, description: "reactor (boundary of the section; consumes ethylene)"}
  - {id: RECYCLE, kind: line, description: recycle gas line through V130}
  - {id: HAC-PUMP, kind: pump, description: HAc feed pump from the HAc tank}
  - {id: LCV130, kind: valve, description: acetic acid feed level control valve, tags: [LCV130.POS]}
  - {id: FI130, kind: sensor, description: acetic acid feed flowmeter, tags: [FI130.PV]}
  - {id: LC130, kind: controller, description: V130 level controller, tags: [LC130.PV, LC130.SV, LC130.MV]}
  - {id: TI130, kind: sensor, description: V130 liquid temperature, tags: [TI130.PV]}
  - {id: HV130, kind: valve, description: steam hand valve to the V130 heater, tags: [HV130.MV]}
  - {id: V130-HEATER, kind: heater, description: steam heater of V130, tags: [V130.STEAM]}

controllers:
  - id: PC130
    pv: PC130.PV
    sv: PC130.SV
    mv: PC130.MV
    action: reverse
    modes: [AUTO, MAN]
    normal_mode: AUTO
    citations:
      - {document: manual, section: pressure-control, excerpt: "PC130 controls the V130 pressure by moving PCV101 on the fresh ethylene feed."}
  - id: LC130
    pv: LC130.PV
    sv: LC130.SV
    mv: LC130.MV
    action: reverse
    modes: [AUTO, MAN]
    normal_mode: AUTO
    citations:
      - {document: manual, section: level-control, excerpt: "LC130 controls the V130 level by moving LCV130 on the acetic acid feed."}

quantities:
  - {id: c2h4_supply_pressure, element: C2H4-FEED, unit: MPaG, description: fresh ethylene supply pressure upstream of PCV101}
  - {id: pcv101_position, element: PCV101, unit: "%", description: actual stem position of PCV101}
  - {id: c2h4_feed_flow, element: PCV101, unit: kmol/h, description: true fresh ethylene flow through PCV101}
  - {id: fi101_reading, element: FI101, unit: kmol/h, description: FI101 transmitter reading}
  - {id: fi101_error, element: FI101, unit: kmol/h, description: error of the FI101 transmitter}
  - {id: v130_pressure, element: V130, unit: MPaG, description: true V130 (gas-loop) pressure}
  - {id: pc130_reading, element: PC130, unit: MPaG, description: PC130 pressure transmitter reading}
  - {id: pc130_error, element: PC130, unit: MPaG, description: error of the PC130 pressure transmitter}
  - {id: pc130_setpoint, element: PC130, unit: MPaG, description: PC130 set value}
  - {id: pc130_output, element: PC130, unit: "%", description: PC130 output (PCV101 command)}
  - {id: c2h4_uptake, element: REACTOR, unit: kmol/h, description: ethylene consumed by the reactor}
  - {id: recycle_gas_flow, element: RECYCLE, unit: kmol/h, description: recycle gas flow through V130}
  - {id: hac_pump_pressure, element: HAC-PUMP, unit: MPaG, description: HAc pump discharge pressure}
  - {id: lcv130_position, element: LCV130, unit: "%", description: actual stem position of LCV130}
  - {id: hac_feed_flow, element: LCV130, unit: kmol/h, description: acetic acid liquid feed to V130}
  - {id: v130_level, element: V130, unit: "%", description: V130 liquid level}
  - {id: lc130_setpoint, element: LC130, unit: "%", description: LC130 set value}
  - {id: lc130_output, element: LC130, unit: "%", description: LC130 output (LCV130 command)}
  - {id: evaporation, element: V130, unit: kmol/h, description: net evaporation of acid in V130}
  - {id: v130_temperature, element: V130, unit: degC, description: V130 liquid temperature}
  - {id: hv130_opening, element: HV130, unit: "%", description: opening of the steam hand valve}
  - {id: steam_supply, element: V130-HEATER, unit: MPaG, description: steam header supply to the heater}
  - {id: steam_duty, element: V130-HEATER, unit: Mcal/min, description: steam duty into V130}

# Normal values, spans and limits as in simulator/signals.py; bands are the qualification
# tolerances (|reading - normal| <= band is "normal").
tags:
  - {tag: PC130.PV, quantity: pc130_reading, unit: MPaG, normal: 0.784, band: 0.005, span: [0.0, 1.5], protected: true, alarm_lo: 0.744, alarm_hi: 0.834, trip_hi: 0.864, description: V130 pressure reading}
  - {tag: PC130.SV, quantity: pc130_setpoint, unit: MPaG, normal: 0.784, band: 0.001, span: [0.0, 1.5], description: PC130 set value}
  - {tag: PC130.MV, quantity: pc130_output, unit: "%", normal: 50.0, band: 1.0, span: [0.0, 100.0], description: PC130 output}
  - {tag: FI101.PV, quantity: fi101_reading, unit: kmol/h, normal: 50.1, band: 2.0, span: [0.0, 150.0], alarm_hi: 90.0, description: fresh ethylene flow}
  - {tag: LC130.PV, quantity: v130_level, unit: "%", normal: 70.0, band: 1.0, span: [0.0, 100.0], protected: true, alarm_lo: 20.0, alarm_hi: 80.0, trip_lo: 10.0, trip_hi: 90.0, description: V130 level}
  - {tag: LC130.SV, quantity: lc130_setpoint, unit: "%", normal: 70.0, band: 0.5, span: [0.0, 100.0], description: LC130 set value}
  - {tag: LC130.MV, quantity: lc130_output, unit: "%", normal: 50.0, band: 1.0, span: [0.0, 100.0], description: LC130 output}
  - {tag: FI130.PV, quantity: hac_feed_flow, unit: kmol/h, normal: 131.5, band: 3.0, span: [0.0, 300.0], alarm_lo: 60.0, description: acetic acid feed flow}
  - {tag: TI130.PV, quantity: v130_temperature, unit: degC, normal: 119.1, band: 0.5, span: [80.0, 160.0], protected: true, alarm_lo: 112.0, alarm_hi: 126.0, description: V130 liquid temperature}
  - {tag: HV130.MV, quantity: hv130_opening, unit: "%", normal: 50.0, band: 0.5, span: [0.0, 100.0], description: steam hand valve opening}
  - {tag: V130.P, quantity: v130_pressure, unit: MPaG, normal: 0.784, band: 0.005, span: [0.0, 1.5], observability: hidden, protected: true, trip_hi: 0.864, description: true V130 pressure}
  - {tag: FEED.C2H4.P, quantity: c2h4_supply_pressure, unit: MPaG, normal: 0.933, band: 0.01, span: [0.0, 1.5], observability: hidden, description: fresh ethylene supply pressure}
  - {tag: PCV101.POS, quantity: pcv101_position, unit: "%", normal: 50.0, band: 1.0, span: [0.0, 100.0], observability: field, description: PCV101 stem position (field check)}
  - {tag: LCV130.POS, quantity: lcv130_position, unit: "%", normal: 50.0, band: 1.0, span: [0.0, 100.0], observability: field, description: LCV130 stem position (field check)}
  - {tag: V130.STEAM, quantity: steam_duty, unit: Mcal/min, normal: 22.2, band: 0.5, span: [0.0, 60.0], observability: hidden, description: steam duty into V130}

manipulables:
  - id: PC130.SV
    kind: setpoint
    tag: PC130.SV
    controller: PC130
    requires_mode: AUTO
    range: [0.50, 0.86]
    max_step: 0.1
    unit: MPaG
    cost: 1
    description: move the PC130 set point (PC130 stays in AUTO)
    citations:
      - {document: manual, section: pressure-control, excerpt: "The set point may be set between 0.50 and 0.86 MPaG; move it by at most 0.1 MPa per minute."}
      - {document: manual, section: pressure-control, excerpt: "Moving PC130.SV opposite to the deviation gives the controller an immediate proportional kick; this is the preferred way to speed up the recovery."}
  - id: PC130.MV
    kind: output
    tag: PC130.MV
    controller: PC130
    requires_mode: MAN
    range: [0.0, 100.0]
    max_step: 10.0
    unit: "%"
    cost: 2
    description: set the PCV101 opening by hand (overrides PC130)
    citations:
      - {document: manual, section: pressure-control, excerpt: "PC130.MV can be set by hand only after PC130 is switched to MAN."}
  - id: PC130.MODE
    kind: mode
    controller: PC130
    cost: 2
    description: switch PC130 between AUTO and MAN
    citations:
      - {document: manual, section: pressure-control, excerpt: "While PC130 is in MAN it does not react to the pressure, and changes of PC130.SV have no effect."}
  - id: LC130.SV
    kind: setpoint
    tag: LC130.SV
    controller: LC130
    requires_mode: AUTO
    range: [20.0, 80.0]
    max_step: 5.0
    unit: "%"
    cost: 1
    description: move the LC130 set point (LC130 stays in AUTO)
    citations:
      - {document: manual, section: level-control, excerpt: "The level set point may be set between 20 and 80 %; move it by at most 5 % per minute."}
  - id: LC130.MV
    kind: output
    tag: LC130.MV
    controller: LC130
    requires_mode: MAN
    range: [0.0, 100.0]
    max_step: 10.0
    unit: "%"
    cost: 2
    description: set the LCV130 opening by hand (overrides LC130)
    citations:
      - {document: manual, section: level-control, excerpt: "LC130.MV can be set by hand only after LC130 is switched to MAN."}
  - id: LC130.MODE
    kind: mode
    controller: LC130
    cost: 2
    description: switch LC130 between AUTO and MAN
    citations:
      - {document: manual, section: level-control, excerpt: "While LC130 is in MAN it does not react to the level."}
  - id: HV130.MV
    kind: manual
    tag: HV130.MV
    range: [0.0, 100.0]
    max_step: 10.0
    unit: "%"
    cost: 1
    description: open or close the steam hand valve
    citations:
      - {document: manual, section: steam-valve, excerpt: "HV130 is a hand valve: the operator may set it between 0 and 100 % at any time, by at most 10 % per minute."}

rules:
  # --- fresh ethylene feed and gas loop ---------------------------------------------------
  - id: R01
    text: IF fresh ethylene feed pressure increases THEN flow on FI101 increases
    if: {quantity: c2h4_supply_pressure, direction: up}
    then: {quantity: c2h4_feed_flow, direction: up}
    delay: immediate
    citations:
      - {document: seed, section: table-1, excerpt: "IF fresh ethylene feed pressure increases THEN flow on FI101 (flowmeter) increases"}
      - {document: manual, section: fresh-ethylene-feed, excerpt: "When the fresh ethylene feed pressure increases, the flow through PCV101 and on FI101 increases at once."}
  - id: R02
    text: IF the fresh ethylene flow increases THEN the FI101 reading increases
    if: {quantity: c2h4_feed_flow, direction: up}
    then: {quantity: fi101_reading, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: fresh-ethylene-feed, excerpt: "The flowmeter FI101 measures the fresh ethylene flow through PCV101."}
  - id: R03
    text: IF the FI101 transmitter error increases THEN the FI101 reading increases (the flow does not change)
    if: {quantity: fi101_error, direction: up}
    then: {quantity: fi101_reading, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: instruments, excerpt: "FI101 reads the fresh ethylene flow; a transmitter fault adds an error to the reading without changing the flow."}
  - id: R04
    text: IF PCV101 opens THEN the fresh ethylene flow increases
    if: {quantity: pcv101_position, direction: up}
    then: {quantity: c2h4_feed_flow, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: fresh-ethylene-feed, excerpt: "The flow through PCV101 rises and falls with the stem position of the valve."}
  - id: R05
    text: IF the PC130 output increases THEN PCV101 opens
    if: {quantity: pc130_output, direction: up}
    then: {quantity: pcv101_position, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: pressure-control, excerpt: "PCV101 follows the PC130 output PC130.MV: its stem position moves with the output."}
  - id: R06
    text: IF the V130 pressure increases THEN the fresh ethylene flow decreases (less pressure drop across PCV101)
    if: {quantity: v130_pressure, direction: up}
    then: {quantity: c2h4_feed_flow, direction: down}
    delay: immediate
    citations:
      - {document: manual, section: fresh-ethylene-feed, excerpt: "A higher pressure in V130 reduces the pressure difference across PCV101 and so reduces the fresh ethylene flow at a given opening."}
  - id: R07
    text: IF the fresh ethylene flow increases THEN the V130 pressure increases
    if: {quantity: c2h4_feed_flow, direction: up}
    then: {quantity: v130_pressure, direction: up}
    delay: fast
    citations:
      - {document: manual, section: vaporizer, excerpt: "More fresh ethylene into the loop raises the V130 pressure, and the pressure keeps rising for as long as the feed exceeds the consumption."}
  - id: R08
    text: IF the reactor's ethylene uptake increases THEN the V130 pressure decreases
    if: {quantity: c2h4_uptake, direction: up}
    then: {quantity: v130_pressure, direction: down}
    delay: fast
    citations:
      - {document: manual, section: vaporizer, excerpt: "The reactor consumes ethylene; when its consumption falls, for example when the catalyst activity drops, the V130 pressure rises."}
  - id: R09
    text: IF the V130 pressure increases THEN the PC130 reading increases
    if: {quantity: v130_pressure, direction: up}
    then: {quantity: pc130_reading, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: pressure-control, excerpt: "PC130 reads the pressure from its transmitter, and the reading follows the true V130 pressure."}
  - id: R10
    text: IF the PC130 transmitter error increases THEN the PC130 reading increases (the true pressure does not change)
    if: {quantity: pc130_error, direction: up}
    then: {quantity: pc130_reading, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: instruments, excerpt: "The PC130 pressure transmitter may drift; a drifting reading moves the controller, and through it the true pressure, while the reading itself stays at the set point."}
  - id: R11
    text: IF pressure of V130 increases THEN PC130 controls to close PCV101
    if: {quantity: pc130_reading, direction: up}
    then: {quantity: pc130_output, direction: down}
    when: [{controller: PC130, mode: AUTO}]
    delay: fast
    citations:
      - {document: seed, section: table-1, excerpt: "IF pressure of V130 (vaporizer) increases THEN PC130 (PID) controls to close PCV101 (valve)"}
      - {document: manual, section: pressure-control, excerpt: "PC130 is reverse acting: if the pressure of V130 increases, PC130 controls to close PCV101."}
  - id: R12
    text: IF PC130.SV is raised THEN PC130 opens PCV101
    if: {quantity: pc130_setpoint, direction: up}
    then: {quantity: pc130_output, direction: up}
    when: [{controller: PC130, mode: AUTO}]
    delay: immediate
    citations:
      - {document: manual, section: pressure-control, excerpt: "Raising the set point PC130.SV makes PC130 open PCV101, and lowering it makes PC130 close PCV101."}
      - {document: manual, section: pressure-control, excerpt: "While PC130 is in MAN it does not react to the pressure, and changes of PC130.SV have no effect."}
  # --- acetic acid feed and level ------------------------------------------------------------
  - id: R13
    text: IF the LC130 output increases THEN LCV130 opens
    if: {quantity: lc130_output, direction: up}
    then: {quantity: lcv130_position, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: level-control, excerpt: "LCV130 follows the LC130 output LC130.MV."}
  - id: R14
    text: IF LCV130 opens THEN the acetic acid feed increases
    if: {quantity: lcv130_position, direction: up}
    then: {quantity: hac_feed_flow, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: liquid-feed, excerpt: "The liquid feed flow follows the opening of LCV130."}
  - id: R15
    text: IF the HAc pump discharge pressure increases THEN the acetic acid feed increases
    if: {quantity: hac_pump_pressure, direction: up}
    then: {quantity: hac_feed_flow, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: liquid-feed, excerpt: "The liquid feed flow also follows the discharge pressure of the HAc feed pump."}
  - id: R16
    text: IF the V130 pressure increases THEN the acetic acid feed decreases (less pressure drop across LCV130)
    if: {quantity: v130_pressure, direction: up}
    then: {quantity: hac_feed_flow, direction: down}
    delay: fast
    citations:
      - {document: manual, section: liquid-feed, excerpt: "A higher V130 pressure lowers the pressure difference across LCV130 and reduces the liquid feed a little."}
  - id: R17
    text: IF the acetic acid feed increases THEN the V130 level increases
    if: {quantity: hac_feed_flow, direction: up}
    then: {quantity: v130_level, direction: up}
    delay: fast
    citations:
      - {document: manual, section: liquid-feed, excerpt: "The liquid level in V130 rises when the liquid feed exceeds the evaporation."}
  - id: R18
    text: IF the evaporation increases THEN the V130 level decreases
    if: {quantity: evaporation, direction: up}
    then: {quantity: v130_level, direction: down}
    delay: fast
    citations:
      - {document: manual, section: liquid-feed, excerpt: "The level falls when the evaporation exceeds the liquid feed."}
  - id: R19
    text: IF liquid level of V130 increases THEN LC130 controls to close LCV130
    if: {quantity: v130_level, direction: up}
    then: {quantity: lc130_output, direction: down}
    when: [{controller: LC130, mode: AUTO}]
    delay: fast
    citations:
      - {document: seed, section: table-1, excerpt: "IF liquid level of V130 (vaporizer) increases THEN LC130 (PID) controls to close LCV130 (valve)"}
      - {document: manual, section: level-control, excerpt: "If the liquid level of V130 increases, LC130 controls to close LCV130."}
  - id: R20
    text: IF LC130.SV is raised THEN LC130 opens LCV130
    if: {quantity: lc130_setpoint, direction: up}
    then: {quantity: lc130_output, direction: up}
    when: [{controller: LC130, mode: AUTO}]
    delay: immediate
    citations:
      - {document: manual, section: level-control, excerpt: "Raising LC130.SV makes LC130 open LCV130, and lowering it makes LC130 close LCV130."}
  # --- heating and evaporation ----------------------------------------------------------------
  - id: R21
    text: IF HV130 opens THEN the steam duty increases
    if: {quantity: hv130_opening, direction: up}
    then: {quantity: steam_duty, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: heating, excerpt: "The hand valve HV130 admits steam to the V130 heater; opening HV130 raises the steam duty."}
  - id: R22
    text: IF the steam supply increases THEN the steam duty increases
    if: {quantity: steam_supply, direction: up}
    then: {quantity: steam_duty, direction: up}
    delay: immediate
    citations:
      - {document: manual, section: heating, excerpt: "The steam duty also depends on the steam supply: if the supply falls, the duty falls while HV130 stays where it is."}
  - id: R23
    text: IF the steam duty increases THEN the evaporation increases
    if: {quantity: steam_duty, direction: up}
    then: {quantity: evaporation, direction: up}
    delay: fast
    citations:
      - {document: manual, section: heating, excerpt: "More steam duty evaporates more acid."}
  - id: R24
    text: IF the steam duty increases THEN the V130 temperature increases
    if: {quantity: steam_duty, direction: up}
    then: {quantity: v130_temperature, direction: up}
    delay: fast
    citations:
      - {document: manual, section: heating, excerpt: "More steam duty raises the liquid temperature."}
  - id: R25
    text: IF the V130 temperature increases THEN the evaporation increases
    if: {quantity: v130_temperature, direction: up}
    then: {quantity: evaporation, direction: up}
    delay: fast
    citations:
      - {document: manual, section: heating, excerpt: "A hotter pool evaporates more acid."}
  - id: R26
    text: IF the evaporation increases THEN the V130 temperature decreases
    if: {quantity: evaporation, direction: up}
    then: {quantity: v130_temperature, direction: down}
    delay: fast
    citations:
      - {document: manual, section: heating, excerpt: "Evaporation takes its latent heat from the pool, so more evaporation cools the liquid."}
  - id: R27
    text: IF the V130 pressure increases THEN the evaporation decreases
    if: {quantity: v130_pressure, direction: up}
    then: {quantity: evaporation, direction: down}
    delay: slow
    citations:
      - {document: manual, section: heating, excerpt: "At a higher pressure the gas takes up less acid vapour, so the evaporation falls slightly and the level creeps up."}
  - id: R28
    text: IF the recycle gas flow through V130 increases THEN the evaporation increases
    if: {quantity: recycle_gas_flow, direction: up}
    then: {quantity: evaporation, direction: up}
    delay: fast
    citations:
      - {document: manual, section: heating, excerpt: "More recycle gas through V130 strips more vapour from the pool, so the evaporation rises."}
  - id: R29
    text: IF the recycle gas flow through V130 increases THEN the V130 temperature decreases
    if: {quantity: recycle_gas_flow, direction: up}
    then: {quantity: v130_temperature, direction: down}
    delay: fast
    citations:
      - {document: manual, section: heating, excerpt: "The recycle gas enters V130 at about 80 °C, well below the pool temperature, so more recycle gas cools the liquid."}
  - id: R30
    text: IF the acetic acid feed increases THEN the V130 temperature decreases
    if: {quantity: hac_feed_flow, direction: up}
    then: {quantity: v130_temperature, direction: down}
    delay: slow
    citations:
      - {document: manual, section: liquid-feed, excerpt: "The liquid feed enters colder than the pool, so more liquid feed slowly lowers the V130 temperature."}

# Known malfunctions: the simulator's registry (simulator/malfunctions.py), names final.
malfunctions:
  - id: mal03
    title: Fresh C2H4 supply pressure change (MAL03)
    description: The fresh ethylene supply pressure steps or ramps to 90-120 % of 0.933 MPaG.
    root: {quantity: c2h4_supply_pressure, direction: up}
    both_directions: true
    prior: 1
    symptoms:
      - {tag: FI101.PV, direction: up}
      - {tag: PC130.PV, direction: up}
      - {tag: PC130.MV, direction: down}
      - {tag: FI130.PV, direction: down}
    citations:
      - {document: manual, section: mal03, excerpt: "When the fresh ethylene supply pressure rises, FI101 jumps at once and the V130 pressure climbs; PC130 closes PCV101, but slowly, so the pressure stays high for more than 30 minutes."}
  - id: pcv101_stuck
    title: PCV101 stuck
    description: PCV101 sticks at a fixed opening and no longer follows PC130.MV.
    root: {quantity: pcv101_position, direction: up}
    both_directions: true
    prior: 3
    disables: [R05]
    symptoms:
      - {tag: FI101.PV, direction: up}
      - {tag: PC130.PV, direction: up}
      - {tag: PC130.MV, direction: down}
      - {tag: PCV101.POS, direction: up}
    citations:
      - {document: manual, section: pcv101-stuck, excerpt: "A stuck PCV101 no longer follows PC130.MV: the controller output falls while the flow on FI101 stays high and the pressure stays high."}
  - id: lcv130_stuck
    title: LCV130 stuck
    description: LCV130 sticks at a fixed opening and no longer follows LC130.MV.
    root: {quantity: lcv130_position, direction: down}
    both_directions: true
    prior: 3
    disables: [R13]
    symptoms:
      - {tag: FI130.PV, direction: down}
      - {tag: LC130.PV, direction: down}
      - {tag: LC130.MV, direction: up}
      - {tag: LCV130.POS, direction: down}
    citations:
      - {document: manual, section: lcv130-stuck, excerpt: "A stuck LCV130 no longer follows LC130.MV: FI130 and the level fall while LC130 opens its output without effect."}
  - id: fi101_bias
    title: FI101 transmitter bias
    description: The FI101 reading is off by a fraction of the true flow.
    root: {quantity: fi101_error, direction: up}
    both_directions: true
    prior: 3
    symptoms:
      - {tag: FI101.PV, direction: up}
      - {tag: PC130.PV, direction: normal}
      - {tag: PC130.MV, direction: normal}
    citations:
      - {document: manual, section: fi101-bias, excerpt: "If FI101 reads high or low while PC130.PV and PC130.MV stay normal, the transmitter is at fault."}
  - id: pc130_drift
    title: PC130 pressure transmitter drift
    description: The PC130 reading drifts away from the true V130 pressure.
    root: {quantity: pc130_error, direction: down}
    both_directions: true
    prior: 3
    symptoms:
      - {tag: FI101.PV, direction: up}
      - {tag: PC130.PV, direction: normal}
      - {tag: PC130.MV, direction: up}
      - {tag: FI130.PV, direction: down}
      - {tag: V130.P, direction: up}
    citations:
      - {document: manual, section: pc130-drift, excerpt: "If the PC130 reading drifts low, PC130 opens PCV101: FI101 and PC130.MV rise while PC130.PV stays at its set point and the true pressure rises."}
  - id: hac_pump_loss
    title: HAc feed pump discharge pressure loss
    description: The HAc feed pump delivers a lower discharge pressure.
    root: {quantity: hac_pump_pressure, direction: down}
    both_directions: false
    prior: 2
    symptoms:
      - {tag: FI130.PV, direction: down}
      - {tag: LC130.PV, direction: down}
      - {tag: LC130.MV, direction: up}
      - {tag: LCV130.POS, direction: up}
    citations:
      - {document: manual, section: hac-pump-loss, excerpt: "A loss of HAc pump discharge pressure lowers FI130 and the level, and LC130 opens LCV130 to compensate."}
  - id: steam_loss
    title: Steam supply loss to the V130 heater
    description: The steam supply to the V130 heater drops.
    root: {quantity: steam_supply, direction: down}
    both_directions: false
    prior: 2
    symptoms:
      - {tag: TI130.PV, direction: down}
      - {tag: LC130.PV, direction: up}
      - {tag: LC130.MV, direction: down}
      - {tag: FI130.PV, direction: down}
    citations:
      - {document: manual, section: steam-loss, excerpt: "A drop of the steam supply lowers TI130 and the evaporation; the level rises and LC130 closes LCV130, so FI130 falls."}
  - id: recycle_gas_change
    title: Recycle gas flow change through V130
    description: The recycle gas flow through V130 rises (or falls).
    root: {quantity: recycle_gas_flow, direction: up}
    both_directions: true
    prior: 2
    symptoms:
      - {tag: LC130.PV, direction: down}
      - {tag: TI130.PV, direction: down}
      - {tag: LC130.MV, direction: up}
      - {tag: FI130.PV, direction: up}
    citations:
      - {document: manual, section: recycle-gas, excerpt: "More recycle gas through V130 raises the evaporation and cools the pool: the level and TI130 fall and LC130 opens LCV130."}
  - id: c2h4_uptake_change
    title: Reactor ethylene uptake change
    description: The reactor consumes less (or more) ethylene, e.g. as the catalyst activity changes.
    root: {quantity: c2h4_uptake, direction: down}
    both_directions: true
    prior: 2
    symptoms:
      - {tag: PC130.PV, direction: up}
      - {tag: PC130.MV, direction: down}
      - {tag: FI101.PV, direction: down}
      - {tag: FI130.PV, direction: down}
    citations:
      - {document: manual, section: c2h4-uptake, excerpt: "When the reactor takes up less ethylene, the V130 pressure rises and PC130 closes PCV101, so FI101 falls; in MAL03, by contrast, FI101 rises."}

# Format 2: the valves' travel. A reading of a tag at the end of its travel (or an observation
# at-high-limit / at-low-limit) says the valve cannot move further that way.
actuators:
  - element: PCV101
    quantity: pcv101_position
    tag: PC130.MV
    controller: PC130
    citations:
      - {document: manual, section: valve-travel, excerpt: "A valve at 100 % cannot open any further, and a valve at 0 % cannot close any further: its controller then cannot act any further in that direction."}
  - element: PCV101
    quantity: pcv101_position
    tag: PCV101.POS
    controller: PC130
    citations:
      - {document: manual, section: valve-travel, excerpt: "PCV101 and LCV130 travel from 0 % (shut) to 100 % (fully open), as their controller outputs do."}
  - element: LCV130
    quantity: lcv130_position
    tag: LC130.MV
    controller: LC130
    citations:
      - {document: manual, section: valve-travel, excerpt: "A valve at 100 % cannot open any further, and a valve at 0 % cannot close any further: its controller then cannot act any further in that direction."}
  - element: LCV130
    quantity: lcv130_position
    tag: LCV130.POS
    controller: LC130
    citations:
      - {document: manual, section: valve-travel, excerpt: "PCV101 and LCV130 travel from 0 % (shut) to 100 % (fully open), as their controller outputs do."}
  - element: HV130
    quantity: hv130_opening
    tag: HV130.MV
    citations:
      - {document: manual, section: valve-travel, excerpt: "HV130 travels from 0 to 100 % as well."}

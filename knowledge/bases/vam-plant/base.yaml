# Knowledge base of the whole VAM plant (vam-plant).
# Format: docs/knowledge-and-planner.md; schema: knowledge/schema/knowledge-base.schema.json.
# Normal values, spans and limits are the vam-plant signal table's (simulator/vam/signals.py); bands are
# qualification tolerances, wide enough that the couplings a loop absorbs within minutes read normal.
format_version: 2
name: vam-plant
title: VAM plant (whole process, Luyben's control structure)
version: 1.0.0
description: Qualitative causal knowledge of the whole vinyl acetate plant (gas loop, reactor, separator,
  absorber, vaporizer, HAc tank, column and decanter) with 14 of its 26 loops, paired with the simulator
  model "vam-plant".
paired_simulator: vam-plant
planner:
  max_path_length: 8
  max_steps: 3
  max_causes: 2
  timeout_s: 10
documents:
- id: manual
  title: 'VAM plant: operating manual'
  path: docs/operating-manual.md
elements:
- id: C2H4-FEED
  kind: feed
  description: fresh ethylene supply header
- id: PCV101
  kind: valve
  description: fresh ethylene make-up valve (moved by PC130)
- id: FI101
  kind: sensor
  description: fresh ethylene flow
  tags:
  - FI101.PV
- id: GAS-LOOP
  kind: line
  description: gas recycle loop (vaporizer to absorber)
  tags:
  - V130.P
- id: O2-FEED
  kind: feed
  description: fresh oxygen supply (FV102)
- id: REACTOR
  kind: unit
  description: tubular reactor with its steam drum
  tags:
  - TI140.PEAK
- id: STEAM-DRUM
  kind: unit
  description: reactor steam drum (heat removal)
- id: COMPRESSOR
  kind: unit
  description: recycle gas compressor
- id: SEP-COOLER
  kind: heater
  description: separator cooler (cooling water)
- id: LCV160
  kind: valve
  description: separator liquid valve (moved by LC160)
- id: COLUMN-PUMP
  kind: pump
  description: column feed pump
- id: SEPARATOR
  kind: vessel
  description: separator
- id: ABSORBER
  kind: vessel
  description: absorber
- id: COLUMN
  kind: unit
  description: azeotropic distillation column
- id: DECANTER
  kind: vessel
  description: column decanter
- id: HAC-FEED
  kind: feed
  description: fresh acetic acid supply (LCV220)
- id: AI190
  kind: sensor
  description: gas recycle chromatograph (AI190.*)
  tags:
  - AI190.CO2
  - AI190.C2H6
- id: AI200
  kind: sensor
  description: column bottom chromatograph (AI200.*)
  tags:
  - AI200.H2O
  - AI200.HAc
- id: PC130
  kind: controller
  description: the gas-loop pressure controller
  tags:
  - PC130.PV
  - PC130.SV
  - PC130.MV
- id: AC140
  kind: controller
  description: the O2 at the reactor inlet controller
  tags:
  - AI140.O2
  - AC140.SV
  - AC140.MV
- id: TC140
  kind: controller
  description: the reactor exit temperature controller
  tags:
  - TC140.PV
  - TC140.SV
  - TC140.MV
- id: TC160
  kind: controller
  description: the separator temperature controller
  tags:
  - TC160.PV
  - TC160.SV
  - TC160.MV
- id: LC160
  kind: controller
  description: the separator level controller
  tags:
  - LC160.PV
  - LC160.SV
  - LC160.MV
- id: LC180
  kind: controller
  description: the absorber base level controller
  tags:
  - LC180.PV
  - LC180.SV
  - LC180.MV
- id: AC190
  kind: controller
  description: the CO2 in the gas recycle controller
  tags:
  - AI190.CO2
  - AC190.SV
  - AC190.MV
- id: AC191
  kind: controller
  description: the C2H6 in the gas recycle controller
  tags:
  - AI190.C2H6
  - AC191.SV
  - AC191.MV
- id: LC130
  kind: controller
  description: the vaporizer level controller
  tags:
  - LC130.PV
  - LC130.SV
  - LC130.MV
- id: FC130
  kind: controller
  description: the liquid recycle to the vaporizer controller
  tags:
  - FC130.PV
  - FC130.SV
  - FC130.MV
- id: LC220
  kind: controller
  description: the HAc tank level controller
  tags:
  - LC220.PV
  - LC220.SV
  - LC220.MV
- id: LC200
  kind: controller
  description: the column base level controller
  tags:
  - LC200.PV
  - LC200.SV
  - LC200.MV
- id: AC200
  kind: controller
  description: the water in the column bottoms controller
  tags:
  - AI200.H2O
  - AC200.SV
  - AC200.MV
- id: LC211
  kind: controller
  description: the decanter organic level controller
  tags:
  - LC211.PV
  - LC211.SV
  - LC211.MV
controllers:
- id: PC130
  pv: PC130.PV
  sv: PC130.SV
  mv: PC130.MV
  action: reverse
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: gas-loop
    excerpt: PC130 controls the gas-loop pressure by moving PCV101 (PC130.MV, kmol/h).
- id: AC140
  pv: AI140.O2
  sv: AC140.SV
  mv: AC140.MV
  action: reverse
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: oxygen
    excerpt: AC140 controls the O2 at the reactor inlet by moving FV102 (AC140.MV, kmol/h).
- id: TC140
  pv: TC140.PV
  sv: TC140.SV
  mv: TC140.MV
  action: reverse
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: reactor
    excerpt: TC140 controls the reactor exit temperature by moving TC141 (TC140.MV, degC).
- id: TC160
  pv: TC160.PV
  sv: TC160.SV
  mv: TC160.MV
  action: direct
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: separator
    excerpt: TC160 controls the separator temperature by moving TCV160 (TC160.MV, degC).
- id: LC160
  pv: LC160.PV
  sv: LC160.SV
  mv: LC160.MV
  action: direct
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: separator
    excerpt: LC160 controls the separator level by moving LCV160 (LC160.MV, kmol/h).
- id: LC180
  pv: LC180.PV
  sv: LC180.SV
  mv: LC180.MV
  action: direct
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: absorber
    excerpt: LC180 controls the absorber base level by moving LCV180 (LC180.MV, kmol/h).
- id: AC190
  pv: AI190.CO2
  sv: AC190.SV
  mv: AC190.MV
  action: direct
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: gas-composition
    excerpt: AC190 controls the CO2 in the gas recycle by moving FV190 (AC190.MV, kmol/h).
- id: AC191
  pv: AI190.C2H6
  sv: AC191.SV
  mv: AC191.MV
  action: direct
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: gas-composition
    excerpt: AC191 controls the C2H6 in the gas recycle by moving FV191 (AC191.MV, kmol/h).
- id: LC130
  pv: LC130.PV
  sv: LC130.SV
  mv: LC130.MV
  action: direct
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: vaporizer
    excerpt: LC130 controls the vaporizer level by moving HV130 (LC130.MV, Mcal/min).
- id: FC130
  pv: FC130.PV
  sv: FC130.SV
  mv: FC130.MV
  action: reverse
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: vaporizer
    excerpt: FC130 controls the liquid recycle to the vaporizer by moving LCV130 (FC130.MV, kmol/h).
- id: LC220
  pv: LC220.PV
  sv: LC220.SV
  mv: LC220.MV
  action: reverse
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: hac-tank
    excerpt: LC220 controls the HAc tank level by moving LCV220 (LC220.MV, kmol/h).
- id: LC200
  pv: LC200.PV
  sv: LC200.SV
  mv: LC200.MV
  action: direct
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: column
    excerpt: LC200 controls the column base level by moving LCV200 (LC200.MV, kmol/h).
- id: AC200
  pv: AI200.H2O
  sv: AC200.SV
  mv: AC200.MV
  action: direct
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: column
    excerpt: AC200 controls the water in the column bottoms by moving FV201 (AC200.MV, kmol/h).
- id: LC211
  pv: LC211.PV
  sv: LC211.SV
  mv: LC211.MV
  action: direct
  modes:
  - AUTO
  - MAN
  normal_mode: AUTO
  citations:
  - document: manual
    section: decanter
    excerpt: LC211 controls the decanter organic level by moving LCV211 (LC211.MV, kmol/h).
quantities:
- id: c2h4_header_pressure
  element: C2H4-FEED
  unit: MPaG
  description: fresh ethylene header pressure upstream of PCV101
- id: pcv101_position
  element: PCV101
  unit: '%'
  description: actual opening of PCV101
- id: c2h4_flow
  element: PCV101
  unit: kmol/h
  description: fresh ethylene flow into the gas loop
- id: loop_pressure
  element: GAS-LOOP
  unit: MPaG
  description: true gas-loop pressure
- id: pc130_error
  element: PC130
  unit: MPaG
  description: error of the PC130 pressure transmitter
- id: compressor_head
  element: COMPRESSOR
  unit: MPa
  description: pressure rise of the recycle compressor
- id: o2_supply
  element: O2-FEED
  unit: fraction
  description: fraction of the asked-for O2 the supply delivers
- id: o2_flow
  element: O2-FEED
  unit: kmol/h
  description: fresh O2 flow delivered to the reactor inlet
- id: reaction_rate
  element: REACTOR
  unit: kmol/h
  description: rate of the VAc and combustion reactions
- id: catalyst_activity
  element: REACTOR
  unit: '-'
  description: catalyst activity
- id: drum_cooling
  element: STEAM-DRUM
  unit: fraction
  description: heat-removal capacity of the steam drum
- id: peak_temperature
  element: REACTOR
  unit: degC
  description: peak tube temperature
- id: tc140_error
  element: TC140
  unit: degC
  description: error of the frozen reactor exit transmitter
- id: sep_cooling
  element: SEP-COOLER
  unit: fraction
  description: cooling capacity of the separator cooler
- id: sep_vapour
  element: SEPARATOR
  unit: kmol/h
  description: condensables carried with the separator vapour
- id: lcv160_position
  element: LCV160
  unit: '%'
  description: actual opening of LCV160
- id: column_pump
  element: COLUMN-PUMP
  unit: '-'
  description: column feed pump running
- id: sep_liquid_out
  element: SEPARATOR
  unit: kmol/h
  description: liquid leaving the separator to the column feed
- id: absorber_liquid_out
  element: ABSORBER
  unit: kmol/h
  description: liquid leaving the absorber base to the column feed
- id: column_feed
  element: COLUMN
  unit: kmol/h
  description: column feed flow
- id: decanter_level
  element: DECANTER
  unit: '%'
  description: true decanter organic level
- id: lc211_error
  element: LC211
  unit: '%'
  description: error of the LC211 level transmitter
- id: bottoms_h2o
  element: COLUMN
  unit: mol%
  description: true water fraction in the column bottoms
- id: bottoms_hac
  element: COLUMN
  unit: mol%
  description: true HAc fraction in the column bottoms
- id: ai200_h2o_reading
  element: AI200
  unit: mol%
  description: AI200 water reading
- id: ai200_error
  element: AI200
  unit: mol%
  description: error of the column bottom analyser
- id: hac_supply
  element: HAC-FEED
  unit: fraction
  description: fraction of the asked-for fresh HAc the supply delivers
- id: fresh_hac_flow
  element: HAC-FEED
  unit: kmol/h
  description: fresh acetic acid flow into the HAc tank
- id: vaporizer_liquid_factor
  element: FC130
  unit: '-'
  description: liquid delivered per liquid asked by FC130
- id: vaporizer_vapour
  element: GAS-LOOP
  unit: kmol/h
  description: acid vapour raised in the vaporizer
- id: c2h6_impurity
  element: C2H4-FEED
  unit: mol%
  description: C2H6 in the fresh ethylene
- id: ai190_error
  element: AI190
  unit: mol%
  description: error of the gas recycle analyser (held reading)
- id: ai200_hold_error
  element: AI200
  unit: mol%
  description: error of the column bottom analyser (held reading)
- id: pc130_setpoint
  element: PC130
  unit: MPaG
  description: PC130 set value
- id: pc130_output
  element: PC130
  unit: kmol/h
  description: PC130 output (fresh C2H4 make-up through PCV101)
- id: pc130_reading
  element: PC130
  unit: MPaG
  description: the gas-loop pressure reading
- id: ac140_setpoint
  element: AC140
  unit: mol%
  description: AC140 set value
- id: ac140_output
  element: AC140
  unit: kmol/h
  description: AC140 output (fresh O2 flow asked of FV102)
- id: reactor_o2
  element: AC140
  unit: mol%
  description: the O2 at the reactor inlet
- id: tc140_setpoint
  element: TC140
  unit: degC
  description: TC140 set value
- id: tc140_output
  element: TC140
  unit: degC
  description: TC140 output (steam-drum / shell temperature)
- id: reactor_temperature
  element: TC140
  unit: degC
  description: the reactor exit temperature
- id: tc160_setpoint
  element: TC160
  unit: degC
  description: TC160 set value
- id: tc160_output
  element: TC160
  unit: degC
  description: TC160 output (separator jacket temperature)
- id: sep_temperature
  element: TC160
  unit: degC
  description: the separator temperature
- id: lc160_setpoint
  element: LC160
  unit: '%'
  description: LC160 set value
- id: lc160_output
  element: LC160
  unit: kmol/h
  description: LC160 output (separator liquid through LCV160)
- id: sep_level
  element: LC160
  unit: '%'
  description: the separator level
- id: lc180_setpoint
  element: LC180
  unit: '%'
  description: LC180 set value
- id: lc180_output
  element: LC180
  unit: kmol/h
  description: LC180 output (absorber base liquid)
- id: absorber_level
  element: LC180
  unit: '%'
  description: the absorber base level
- id: ac190_setpoint
  element: AC190
  unit: mol%
  description: AC190 set value
- id: ac190_output
  element: AC190
  unit: kmol/h
  description: AC190 output (gas to CO2 removal)
- id: co2_fraction
  element: AC190
  unit: mol%
  description: the CO2 in the gas recycle
- id: ac191_setpoint
  element: AC191
  unit: mol%
  description: AC191 set value
- id: ac191_output
  element: AC191
  unit: kmol/h
  description: AC191 output (purge flow)
- id: c2h6_fraction
  element: AC191
  unit: mol%
  description: the C2H6 in the gas recycle
- id: lc130_setpoint
  element: LC130
  unit: '%'
  description: LC130 set value
- id: lc130_output
  element: LC130
  unit: Mcal/min
  description: LC130 output (vaporizer heat duty)
- id: vaporizer_level
  element: LC130
  unit: '%'
  description: the vaporizer level
- id: fc130_setpoint
  element: FC130
  unit: kmol/h
  description: FC130 set value
- id: fc130_output
  element: FC130
  unit: kmol/h
  description: FC130 output (liquid HAc asked through LCV130)
- id: hac_liquid_flow
  element: FC130
  unit: kmol/h
  description: the liquid HAc flow to the vaporizer
- id: lc220_setpoint
  element: LC220
  unit: '%'
  description: LC220 set value
- id: lc220_output
  element: LC220
  unit: kmol/h
  description: LC220 output (fresh HAc asked of LCV220)
- id: hac_tank_level
  element: LC220
  unit: '%'
  description: the HAc tank level
- id: lc200_setpoint
  element: LC200
  unit: '%'
  description: LC200 set value
- id: lc200_output
  element: LC200
  unit: kmol/h
  description: LC200 output (column bottoms to the HAc tank)
- id: column_level
  element: LC200
  unit: '%'
  description: the column base level
- id: ac200_setpoint
  element: AC200
  unit: mol%
  description: AC200 set value
- id: ac200_output
  element: AC200
  unit: kmol/h
  description: AC200 output (organic reflux)
- id: bottoms_h2o_reading
  element: AC200
  unit: mol%
  description: the water in the column bottoms (AI200)
- id: lc211_setpoint
  element: LC211
  unit: '%'
  description: LC211 set value
- id: lc211_output
  element: LC211
  unit: kmol/h
  description: LC211 output (organic product)
- id: lc211_reading
  element: LC211
  unit: '%'
  description: the decanter organic level reading
tags:
- tag: PC130.PV
  quantity: pc130_reading
  unit: MPaG
  normal: 0.7812039335255503
  band: 0.005
  span:
  - -0.101325
  - 1.2776264586336723
  protected: true
  alarm_hi: 0.8294672345777288
  trip_hi: 0.8639410210435706
  description: the gas-loop pressure reading
- tag: PC130.SV
  quantity: pc130_setpoint
  unit: MPaG
  normal: 0.7812039335255503
  band: 0.00013789514586336722
  span:
  - -0.101325
  - 1.2776264586336723
  description: PC130 set value
- tag: PC130.MV
  quantity: pc130_output
  unit: kmol/h
  normal: 50.1132
  band: 1.0
  span:
  - 0.0
  - 453.59999999999997
  description: PC130 output (fresh C2H4 make-up through PCV101)
- tag: AI140.O2
  quantity: reactor_o2
  unit: mol%
  normal: 7.5
  band: 0.2
  span:
  - 0.0
  - 20.0
  protected: true
  alarm_hi: 7.8
  trip_hi: 8.0
  description: the O2 at the reactor inlet
- tag: AC140.SV
  quantity: ac140_setpoint
  unit: mol%
  normal: 7.5
  band: 0.002
  span:
  - 0.0
  - 20.0
  description: AC140 set value
- tag: AC140.MV
  quantity: ac140_output
  unit: kmol/h
  normal: 31.405799999999996
  band: 1.5
  span:
  - 0.0
  - 136.07999999999998
  description: AC140 output (fresh O2 flow asked of FV102)
- tag: TC140.PV
  quantity: reactor_temperature
  unit: degC
  normal: 159.17
  band: 1.0
  span:
  - 0.0
  - 200.0
  protected: true
  description: the reactor exit temperature
- tag: TC140.SV
  quantity: tc140_setpoint
  unit: degC
  normal: 159.17
  band: 0.02
  span:
  - 0.0
  - 200.0
  description: TC140 set value
- tag: TC140.MV
  quantity: tc140_output
  unit: degC
  normal: 135.02
  band: 0.5
  span:
  - 110.0
  - 150.0
  description: TC140 output (steam-drum / shell temperature)
- tag: TC160.PV
  quantity: sep_temperature
  unit: degC
  normal: 40.0
  band: 0.5
  span:
  - 0.0
  - 80.0
  description: the separator temperature
- tag: TC160.SV
  quantity: tc160_setpoint
  unit: degC
  normal: 40.0
  band: 0.008
  span:
  - 0.0
  - 80.0
  description: TC160 set value
- tag: TC160.MV
  quantity: tc160_output
  unit: degC
  normal: 36.001
  band: 1.0
  span:
  - 0.0
  - 80.0
  description: TC160 output (separator jacket temperature)
- tag: LC160.PV
  quantity: sep_level
  unit: '%'
  normal: 50.0
  band: 1.0
  span:
  - 0.0
  - 100.0
  protected: true
  alarm_lo: 10.0
  alarm_hi: 90.0
  description: the separator level
- tag: LC160.SV
  quantity: lc160_setpoint
  unit: '%'
  normal: 50.0
  band: 0.01
  span:
  - 0.0
  - 100.0
  description: LC160 set value
- tag: LC160.MV
  quantity: lc160_output
  unit: kmol/h
  normal: 165.264
  band: 5.0
  span:
  - 0.0
  - 272.15999999999997
  description: LC160 output (separator liquid through LCV160)
- tag: LC180.PV
  quantity: absorber_level
  unit: '%'
  normal: 50.0
  band: 1.0
  span:
  - 0.0
  - 100.0
  protected: true
  alarm_lo: 10.0
  alarm_hi: 90.0
  description: the absorber base level
- tag: LC180.SV
  quantity: lc180_setpoint
  unit: '%'
  normal: 50.0
  band: 0.01
  span:
  - 0.0
  - 100.0
  description: LC180 set value
- tag: LC180.MV
  quantity: lc180_output
  unit: kmol/h
  normal: 72.822
  band: 4.0
  span:
  - 0.0
  - 272.15999999999997
  description: LC180 output (absorber base liquid)
- tag: AI190.CO2
  quantity: co2_fraction
  unit: mol%
  normal: 0.7303999999999999
  band: 0.05
  span:
  - 0.0
  - 50.0
  description: the CO2 in the gas recycle
- tag: AC190.SV
  quantity: ac190_setpoint
  unit: mol%
  normal: 0.76393
  band: 0.005
  span:
  - 0.0
  - 50.0
  description: AC190 set value
- tag: AC190.MV
  quantity: ac190_output
  unit: kmol/h
  normal: 393.186
  band: 5.0
  span:
  - 0.0
  - 1360.8
  description: AC190 output (gas to CO2 removal)
- tag: AI190.C2H6
  quantity: c2h6_fraction
  unit: mol%
  normal: 24.9191
  band: 0.06
  span:
  - 0.0
  - 100.0
  description: the C2H6 in the gas recycle
- tag: AC191.SV
  quantity: ac191_setpoint
  unit: mol%
  normal: 25.0
  band: 0.01
  span:
  - 0.0
  - 100.0
  description: AC191 set value
- tag: AC191.MV
  quantity: ac191_output
  unit: kmol/h
  normal: 0.18942
  band: 0.02
  span:
  - 0.0
  - 1.3608
  description: AC191 output (purge flow)
- tag: LC130.PV
  quantity: vaporizer_level
  unit: '%'
  normal: 70.0
  band: 1.0
  span:
  - 0.0
  - 100.0
  protected: true
  alarm_lo: 10.0
  alarm_hi: 90.0
  description: the vaporizer level
- tag: LC130.SV
  quantity: lc130_setpoint
  unit: '%'
  normal: 70.0
  band: 0.01
  span:
  - 0.0
  - 100.0
  description: LC130 set value
- tag: LC130.MV
  quantity: lc130_output
  unit: Mcal/min
  normal: 21.877
  band: 1.0
  span:
  - 0.0
  - 1433.4
  description: LC130 output (vaporizer heat duty)
- tag: FC130.PV
  quantity: hac_liquid_flow
  unit: kmol/h
  normal: 131.544
  band: 1.0
  span:
  - 0.0
  - 272.15999999999997
  description: the liquid HAc flow to the vaporizer
- tag: FC130.SV
  quantity: fc130_setpoint
  unit: kmol/h
  normal: 131.544
  band: 0.027215999999999997
  span:
  - 0.0
  - 272.15999999999997
  description: FC130 set value
- tag: FC130.MV
  quantity: fc130_output
  unit: kmol/h
  normal: 131.544
  band: 1.0
  span:
  - 0.0
  - 272.15999999999997
  description: FC130 output (liquid HAc asked through LCV130)
- tag: LC220.PV
  quantity: hac_tank_level
  unit: '%'
  normal: 50.0
  band: 1.0
  span:
  - 0.0
  - 100.0
  protected: true
  alarm_lo: 10.0
  alarm_hi: 90.0
  description: the HAc tank level
- tag: LC220.SV
  quantity: lc220_setpoint
  unit: '%'
  normal: 50.0
  band: 0.01
  span:
  - 0.0
  - 100.0
  description: LC220 set value
- tag: LC220.MV
  quantity: lc220_output
  unit: kmol/h
  normal: 47.4018
  band: 2.5
  span:
  - 0.0
  - 272.15999999999997
  description: LC220 output (fresh HAc asked of LCV220)
- tag: LC200.PV
  quantity: column_level
  unit: '%'
  normal: 50.0
  band: 1.0
  span:
  - 0.0
  - 100.0
  protected: true
  alarm_lo: 10.0
  alarm_hi: 90.0
  description: the column base level
- tag: LC200.SV
  quantity: lc200_setpoint
  unit: '%'
  normal: 50.0
  band: 0.01
  span:
  - 0.0
  - 100.0
  description: LC200 set value
- tag: LC200.MV
  quantity: lc200_output
  unit: kmol/h
  normal: 129.504
  band: 2.0
  span:
  - 0.0
  - 272.15999999999997
  description: LC200 output (column bottoms to the HAc tank)
- tag: AI200.H2O
  quantity: bottoms_h2o_reading
  unit: mol%
  normal: 9.344
  band: 0.1
  span:
  - 0.0
  - 20.0
  description: the water in the column bottoms (AI200)
- tag: AC200.SV
  quantity: ac200_setpoint
  unit: mol%
  normal: 9.344
  band: 0.002
  span:
  - 0.0
  - 20.0
  description: AC200 set value
- tag: AC200.MV
  quantity: ac200_output
  unit: kmol/h
  normal: 299.094
  band: 5.0
  span:
  - 0.0
  - 453.59999999999997
  description: AC200 output (organic reflux)
- tag: LC211.PV
  quantity: lc211_reading
  unit: '%'
  normal: 50.0
  band: 1.0
  span:
  - 0.0
  - 100.0
  protected: true
  alarm_lo: 10.0
  alarm_hi: 90.0
  description: the decanter organic level reading
- tag: LC211.SV
  quantity: lc211_setpoint
  unit: '%'
  normal: 50.0
  band: 0.01
  span:
  - 0.0
  - 100.0
  description: LC211 set value
- tag: LC211.MV
  quantity: lc211_output
  unit: kmol/h
  normal: 49.739999999999995
  band: 1.0
  span:
  - 0.0
  - 144.0
  description: LC211 output (organic product)
- tag: FI101.PV
  quantity: c2h4_flow
  unit: kmol/h
  normal: 50.1132
  band: 0.8
  span:
  - 0.0
  - 150.0
  description: fresh C2H4 flow through PCV101
- tag: AI200.HAc
  quantity: bottoms_hac
  unit: mol%
  normal: 90.655
  band: 0.1
  span:
  - 0.0
  - 100.0
  description: HAc in the column bottoms (AI200)
- tag: V130.P
  quantity: loop_pressure
  unit: MPaG
  normal: 0.7812039335255503
  band: 0.005
  span:
  - 0.0
  - 1.2776264586336723
  observability: hidden
  protected: true
  description: true gas-loop pressure at the vaporizer
- tag: TI140.PEAK
  quantity: peak_temperature
  unit: degC
  normal: 162.0
  band: 1.0
  span:
  - 0.0
  - 250.0
  observability: hidden
  protected: true
  trip_hi: 200.0
  description: peak reactor tube temperature
manipulables:
- id: PC130.SV
  kind: setpoint
  tag: PC130.SV
  controller: PC130
  requires_mode: AUTO
  range:
  - -0.101325
  - 0.8294672345777288
  max_step: 0.06894757293168362
  unit: MPaG
  cost: 1
  description: move the PC130 set value (PC130 stays in AUTO)
  citations:
  - document: manual
    section: gas-loop
    excerpt: PC130.SV may be set between -0.101325 and 0.829467 MPaG, by at most 0.06895 MPaG per minute.
- id: PC130.MV
  kind: output
  tag: PC130.MV
  controller: PC130
  requires_mode: MAN
  range:
  - 0.0
  - 453.59999999999997
  max_step: 45.36
  unit: kmol/h
  cost: 2
  description: set the PC130 output by hand (overrides PC130)
  citations:
  - document: manual
    section: modes
    excerpt: PC130.MV can be set by hand only after PC130 is switched to MAN, by at most 45.36 kmol/h
      per minute.
- id: PC130.MODE
  kind: mode
  controller: PC130
  cost: 2
  description: switch PC130 between AUTO and MAN
  citations:
  - document: manual
    section: modes
    excerpt: While PC130 is in MAN it does not react to its measurement, and changes of PC130.SV have
      no effect.
- id: AC140.SV
  kind: setpoint
  tag: AC140.SV
  controller: AC140
  requires_mode: AUTO
  range:
  - 0.0
  - 7.8
  max_step: 1.0
  unit: mol%
  cost: 2
  description: move the AC140 set value (AC140 stays in AUTO)
  citations:
  - document: manual
    section: oxygen
    excerpt: AC140.SV may be set between 0 and 7.8 mol%, by at most 1 mol% per minute.
- id: AC140.MV
  kind: output
  tag: AC140.MV
  controller: AC140
  requires_mode: MAN
  range:
  - 0.0
  - 136.07999999999998
  max_step: 13.607999999999999
  unit: kmol/h
  cost: 2
  description: set the AC140 output by hand (overrides AC140)
  citations:
  - document: manual
    section: modes
    excerpt: AC140.MV can be set by hand only after AC140 is switched to MAN, by at most 13.61 kmol/h
      per minute.
- id: AC140.MODE
  kind: mode
  controller: AC140
  cost: 2
  description: switch AC140 between AUTO and MAN
  citations:
  - document: manual
    section: modes
    excerpt: While AC140 is in MAN it does not react to its measurement, and changes of AC140.SV have
      no effect.
- id: TC140.SV
  kind: setpoint
  tag: TC140.SV
  controller: TC140
  requires_mode: AUTO
  range:
  - 0.0
  - 200.0
  max_step: 10.0
  unit: degC
  cost: 3
  description: move the TC140 set value (TC140 stays in AUTO)
  citations:
  - document: manual
    section: reactor
    excerpt: TC140.SV may be set between 0 and 200 degC, by at most 10 degC per minute.
- id: TC140.MV
  kind: output
  tag: TC140.MV
  controller: TC140
  requires_mode: MAN
  range:
  - 110.0
  - 150.0
  max_step: 4.0
  unit: degC
  cost: 2
  description: set the TC140 output by hand (overrides TC140)
  citations:
  - document: manual
    section: modes
    excerpt: TC140.MV can be set by hand only after TC140 is switched to MAN, by at most 4 degC per minute.
- id: TC140.MODE
  kind: mode
  controller: TC140
  cost: 2
  description: switch TC140 between AUTO and MAN
  citations:
  - document: manual
    section: modes
    excerpt: While TC140 is in MAN it does not react to its measurement, and changes of TC140.SV have
      no effect.
- id: TC160.SV
  kind: setpoint
  tag: TC160.SV
  controller: TC160
  requires_mode: AUTO
  range:
  - 0.0
  - 80.0
  max_step: 4.0
  unit: degC
  cost: 1
  description: move the TC160 set value (TC160 stays in AUTO)
  citations:
  - document: manual
    section: separator
    excerpt: TC160.SV may be set between 0 and 80 degC, by at most 4 degC per minute.
- id: LC160.SV
  kind: setpoint
  tag: LC160.SV
  controller: LC160
  requires_mode: AUTO
  range:
  - 10.0
  - 90.0
  max_step: 5.0
  unit: '%'
  cost: 1
  description: move the LC160 set value (LC160 stays in AUTO)
  citations:
  - document: manual
    section: separator
    excerpt: LC160.SV may be set between 10 and 90 %, by at most 5 % per minute.
- id: LC160.MV
  kind: output
  tag: LC160.MV
  controller: LC160
  requires_mode: MAN
  range:
  - 0.0
  - 272.15999999999997
  max_step: 27.215999999999998
  unit: kmol/h
  cost: 2
  description: set the LC160 output by hand (overrides LC160)
  citations:
  - document: manual
    section: modes
    excerpt: LC160.MV can be set by hand only after LC160 is switched to MAN, by at most 27.22 kmol/h
      per minute.
- id: LC160.MODE
  kind: mode
  controller: LC160
  cost: 2
  description: switch LC160 between AUTO and MAN
  citations:
  - document: manual
    section: modes
    excerpt: While LC160 is in MAN it does not react to its measurement, and changes of LC160.SV have
      no effect.
- id: LC180.SV
  kind: setpoint
  tag: LC180.SV
  controller: LC180
  requires_mode: AUTO
  range:
  - 10.0
  - 90.0
  max_step: 5.0
  unit: '%'
  cost: 1
  description: move the LC180 set value (LC180 stays in AUTO)
  citations:
  - document: manual
    section: absorber
    excerpt: LC180.SV may be set between 10 and 90 %, by at most 5 % per minute.
- id: AC190.SV
  kind: setpoint
  tag: AC190.SV
  controller: AC190
  requires_mode: AUTO
  range:
  - 0.0
  - 50.0
  max_step: 2.5
  unit: mol%
  cost: 2
  description: move the AC190 set value (AC190 stays in AUTO)
  citations:
  - document: manual
    section: gas-composition
    excerpt: AC190.SV may be set between 0 and 50 mol%, by at most 2.5 mol% per minute.
- id: AC191.SV
  kind: setpoint
  tag: AC191.SV
  controller: AC191
  requires_mode: AUTO
  range:
  - 0.0
  - 100.0
  max_step: 5.0
  unit: mol%
  cost: 2
  description: move the AC191 set value (AC191 stays in AUTO)
  citations:
  - document: manual
    section: gas-composition
    excerpt: AC191.SV may be set between 0 and 100 mol%, by at most 5 mol% per minute.
- id: LC130.SV
  kind: setpoint
  tag: LC130.SV
  controller: LC130
  requires_mode: AUTO
  range:
  - 10.0
  - 90.0
  max_step: 5.0
  unit: '%'
  cost: 1
  description: move the LC130 set value (LC130 stays in AUTO)
  citations:
  - document: manual
    section: vaporizer
    excerpt: LC130.SV may be set between 10 and 90 %, by at most 5 % per minute.
- id: FC130.SV
  kind: setpoint
  tag: FC130.SV
  controller: FC130
  requires_mode: AUTO
  range:
  - 0.0
  - 272.15999999999997
  max_step: 27.215999999999998
  unit: kmol/h
  cost: 1
  description: move the FC130 set value (FC130 stays in AUTO)
  citations:
  - document: manual
    section: vaporizer
    excerpt: FC130.SV may be set between 0 and 272.16 kmol/h, by at most 27.22 kmol/h per minute.
- id: LC220.SV
  kind: setpoint
  tag: LC220.SV
  controller: LC220
  requires_mode: AUTO
  range:
  - 10.0
  - 90.0
  max_step: 5.0
  unit: '%'
  cost: 1
  description: move the LC220 set value (LC220 stays in AUTO)
  citations:
  - document: manual
    section: hac-tank
    excerpt: LC220.SV may be set between 10 and 90 %, by at most 5 % per minute.
- id: LC220.MV
  kind: output
  tag: LC220.MV
  controller: LC220
  requires_mode: MAN
  range:
  - 0.0
  - 272.15999999999997
  max_step: 27.215999999999998
  unit: kmol/h
  cost: 2
  description: set the LC220 output by hand (overrides LC220)
  citations:
  - document: manual
    section: modes
    excerpt: LC220.MV can be set by hand only after LC220 is switched to MAN, by at most 27.22 kmol/h
      per minute.
- id: LC220.MODE
  kind: mode
  controller: LC220
  cost: 2
  description: switch LC220 between AUTO and MAN
  citations:
  - document: manual
    section: modes
    excerpt: While LC220 is in MAN it does not react to its measurement, and changes of LC220.SV have
      no effect.
- id: LC200.SV
  kind: setpoint
  tag: LC200.SV
  controller: LC200
  requires_mode: AUTO
  range:
  - 10.0
  - 90.0
  max_step: 5.0
  unit: '%'
  cost: 1
  description: move the LC200 set value (LC200 stays in AUTO)
  citations:
  - document: manual
    section: column
    excerpt: LC200.SV may be set between 10 and 90 %, by at most 5 % per minute.
- id: AC200.SV
  kind: setpoint
  tag: AC200.SV
  controller: AC200
  requires_mode: AUTO
  range:
  - 0.0
  - 20.0
  max_step: 1.0
  unit: mol%
  cost: 2
  description: move the AC200 set value (AC200 stays in AUTO)
  citations:
  - document: manual
    section: column
    excerpt: AC200.SV may be set between 0 and 20 mol%, by at most 1 mol% per minute.
- id: AC200.MV
  kind: output
  tag: AC200.MV
  controller: AC200
  requires_mode: MAN
  range:
  - 0.0
  - 453.59999999999997
  max_step: 45.36
  unit: kmol/h
  cost: 2
  description: set the AC200 output by hand (overrides AC200)
  citations:
  - document: manual
    section: modes
    excerpt: AC200.MV can be set by hand only after AC200 is switched to MAN, by at most 45.36 kmol/h
      per minute.
- id: AC200.MODE
  kind: mode
  controller: AC200
  cost: 2
  description: switch AC200 between AUTO and MAN
  citations:
  - document: manual
    section: modes
    excerpt: While AC200 is in MAN it does not react to its measurement, and changes of AC200.SV have
      no effect.
- id: LC211.SV
  kind: setpoint
  tag: LC211.SV
  controller: LC211
  requires_mode: AUTO
  range:
  - 10.0
  - 90.0
  max_step: 5.0
  unit: '%'
  cost: 1
  description: move the LC211 set value (LC211 stays in AUTO)
  citations:
  - document: manual
    section: decanter
    excerpt: LC211.SV may be set between 10 and 90 %, by at most 5 % per minute.
- id: LC211.MV
  kind: output
  tag: LC211.MV
  controller: LC211
  requires_mode: MAN
  range:
  - 0.0
  - 144.0
  max_step: 14.4
  unit: kmol/h
  cost: 2
  description: set the LC211 output by hand (overrides LC211)
  citations:
  - document: manual
    section: modes
    excerpt: LC211.MV can be set by hand only after LC211 is switched to MAN, by at most 14.4 kmol/h per
      minute.
- id: LC211.MODE
  kind: mode
  controller: LC211
  cost: 2
  description: switch LC211 between AUTO and MAN
  citations:
  - document: manual
    section: modes
    excerpt: While LC211 is in MAN it does not react to its measurement, and changes of LC211.SV have
      no effect.
rules:
- id: P01
  text: IF the gas-loop pressure reading increases THEN PC130 lowers its output
  if:
    quantity: pc130_reading
    direction: up
  then:
    quantity: pc130_output
    direction: down
  when:
  - controller: PC130
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: gas-loop
    excerpt: 'PC130 is reverse acting: when the gas-loop pressure reading rises, PC130 lowers PC130.MV.'
- id: P02
  text: IF PC130.SV is raised THEN PC130 raises its output
  if:
    quantity: pc130_setpoint
    direction: up
  then:
    quantity: pc130_output
    direction: up
  when:
  - controller: PC130
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: gas-loop
    excerpt: Raising PC130.SV makes PC130 raise its output at once; lowering it does the opposite.
- id: P03
  text: IF the O2 at the reactor inlet increases THEN AC140 lowers its output
  if:
    quantity: reactor_o2
    direction: up
  then:
    quantity: ac140_output
    direction: down
  when:
  - controller: AC140
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: oxygen
    excerpt: 'AC140 is reverse acting: when the O2 at the reactor inlet rises, AC140 lowers AC140.MV.'
- id: P04
  text: IF AC140.SV is raised THEN AC140 raises its output
  if:
    quantity: ac140_setpoint
    direction: up
  then:
    quantity: ac140_output
    direction: up
  when:
  - controller: AC140
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: oxygen
    excerpt: Raising AC140.SV makes AC140 raise its output at once; lowering it does the opposite.
- id: P05
  text: IF the reactor exit temperature increases THEN TC140 lowers its output
  if:
    quantity: reactor_temperature
    direction: up
  then:
    quantity: tc140_output
    direction: down
  when:
  - controller: TC140
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: reactor
    excerpt: 'TC140 is reverse acting: when the reactor exit temperature rises, TC140 lowers TC140.MV.'
- id: P06
  text: IF TC140.SV is raised THEN TC140 raises its output
  if:
    quantity: tc140_setpoint
    direction: up
  then:
    quantity: tc140_output
    direction: up
  when:
  - controller: TC140
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: reactor
    excerpt: Raising TC140.SV makes TC140 raise its output at once; lowering it does the opposite.
- id: P07
  text: IF the separator temperature increases THEN TC160 raises its output
  if:
    quantity: sep_temperature
    direction: up
  then:
    quantity: tc160_output
    direction: up
  when:
  - controller: TC160
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: separator
    excerpt: 'TC160 is direct acting: when the separator temperature rises, TC160 raises TC160.MV.'
- id: P08
  text: IF TC160.SV is raised THEN TC160 lowers its output
  if:
    quantity: tc160_setpoint
    direction: up
  then:
    quantity: tc160_output
    direction: down
  when:
  - controller: TC160
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: separator
    excerpt: Raising TC160.SV makes TC160 lower its output at once; lowering it does the opposite.
- id: P09
  text: IF the separator level increases THEN LC160 raises its output
  if:
    quantity: sep_level
    direction: up
  then:
    quantity: lc160_output
    direction: up
  when:
  - controller: LC160
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: separator
    excerpt: 'LC160 is direct acting: when the separator level rises, LC160 raises LC160.MV.'
- id: P10
  text: IF LC160.SV is raised THEN LC160 lowers its output
  if:
    quantity: lc160_setpoint
    direction: up
  then:
    quantity: lc160_output
    direction: down
  when:
  - controller: LC160
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: separator
    excerpt: Raising LC160.SV makes LC160 lower its output at once; lowering it does the opposite.
- id: P11
  text: IF the absorber base level increases THEN LC180 raises its output
  if:
    quantity: absorber_level
    direction: up
  then:
    quantity: lc180_output
    direction: up
  when:
  - controller: LC180
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: absorber
    excerpt: 'LC180 is direct acting: when the absorber base level rises, LC180 raises LC180.MV.'
- id: P12
  text: IF LC180.SV is raised THEN LC180 lowers its output
  if:
    quantity: lc180_setpoint
    direction: up
  then:
    quantity: lc180_output
    direction: down
  when:
  - controller: LC180
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: absorber
    excerpt: Raising LC180.SV makes LC180 lower its output at once; lowering it does the opposite.
- id: P13
  text: IF the CO2 in the gas recycle increases THEN AC190 raises its output
  if:
    quantity: co2_fraction
    direction: up
  then:
    quantity: ac190_output
    direction: up
  when:
  - controller: AC190
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: gas-composition
    excerpt: 'AC190 is direct acting: when the CO2 in the gas recycle rises, AC190 raises AC190.MV.'
- id: P14
  text: IF AC190.SV is raised THEN AC190 lowers its output
  if:
    quantity: ac190_setpoint
    direction: up
  then:
    quantity: ac190_output
    direction: down
  when:
  - controller: AC190
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: gas-composition
    excerpt: Raising AC190.SV makes AC190 lower its output at once; lowering it does the opposite.
- id: P15
  text: IF the C2H6 in the gas recycle increases THEN AC191 raises its output
  if:
    quantity: c2h6_fraction
    direction: up
  then:
    quantity: ac191_output
    direction: up
  when:
  - controller: AC191
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: gas-composition
    excerpt: 'AC191 is direct acting: when the C2H6 in the gas recycle rises, AC191 raises AC191.MV.'
- id: P16
  text: IF AC191.SV is raised THEN AC191 lowers its output
  if:
    quantity: ac191_setpoint
    direction: up
  then:
    quantity: ac191_output
    direction: down
  when:
  - controller: AC191
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: gas-composition
    excerpt: Raising AC191.SV makes AC191 lower its output at once; lowering it does the opposite.
- id: P17
  text: IF the vaporizer level increases THEN LC130 raises its output
  if:
    quantity: vaporizer_level
    direction: up
  then:
    quantity: lc130_output
    direction: up
  when:
  - controller: LC130
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: vaporizer
    excerpt: 'LC130 is direct acting: when the vaporizer level rises, LC130 raises LC130.MV.'
- id: P18
  text: IF LC130.SV is raised THEN LC130 lowers its output
  if:
    quantity: lc130_setpoint
    direction: up
  then:
    quantity: lc130_output
    direction: down
  when:
  - controller: LC130
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: vaporizer
    excerpt: Raising LC130.SV makes LC130 lower its output at once; lowering it does the opposite.
- id: P19
  text: IF FC130.SV is raised THEN FC130 delivers more
  if:
    quantity: fc130_setpoint
    direction: up
  then:
    quantity: fc130_output
    direction: up
  when:
  - controller: FC130
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: vaporizer
    excerpt: 'FC130 is a fixed flow loop: its output follows its set value, so raising FC130.SV raises
      the flow it delivers.'
- id: P20
  text: IF the HAc tank level increases THEN LC220 lowers its output
  if:
    quantity: hac_tank_level
    direction: up
  then:
    quantity: lc220_output
    direction: down
  when:
  - controller: LC220
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: hac-tank
    excerpt: 'LC220 is reverse acting: when the HAc tank level rises, LC220 lowers LC220.MV.'
- id: P21
  text: IF LC220.SV is raised THEN LC220 raises its output
  if:
    quantity: lc220_setpoint
    direction: up
  then:
    quantity: lc220_output
    direction: up
  when:
  - controller: LC220
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: hac-tank
    excerpt: Raising LC220.SV makes LC220 raise its output at once; lowering it does the opposite.
- id: P22
  text: IF the column base level increases THEN LC200 raises its output
  if:
    quantity: column_level
    direction: up
  then:
    quantity: lc200_output
    direction: up
  when:
  - controller: LC200
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: column
    excerpt: 'LC200 is direct acting: when the column base level rises, LC200 raises LC200.MV.'
- id: P23
  text: IF LC200.SV is raised THEN LC200 lowers its output
  if:
    quantity: lc200_setpoint
    direction: up
  then:
    quantity: lc200_output
    direction: down
  when:
  - controller: LC200
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: column
    excerpt: Raising LC200.SV makes LC200 lower its output at once; lowering it does the opposite.
- id: P24
  text: IF the water in the column bottoms (AI200) increases THEN AC200 raises its output
  if:
    quantity: bottoms_h2o_reading
    direction: up
  then:
    quantity: ac200_output
    direction: up
  when:
  - controller: AC200
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: column
    excerpt: 'AC200 is direct acting: when the water in the column bottoms (AI200) rises, AC200 raises
      AC200.MV.'
- id: P25
  text: IF AC200.SV is raised THEN AC200 lowers its output
  if:
    quantity: ac200_setpoint
    direction: up
  then:
    quantity: ac200_output
    direction: down
  when:
  - controller: AC200
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: column
    excerpt: Raising AC200.SV makes AC200 lower its output at once; lowering it does the opposite.
- id: P26
  text: IF the decanter organic level reading increases THEN LC211 raises its output
  if:
    quantity: lc211_reading
    direction: up
  then:
    quantity: lc211_output
    direction: up
  when:
  - controller: LC211
    mode: AUTO
  delay: fast
  citations:
  - document: manual
    section: decanter
    excerpt: 'LC211 is direct acting: when the decanter organic level reading rises, LC211 raises LC211.MV.'
- id: P27
  text: IF LC211.SV is raised THEN LC211 lowers its output
  if:
    quantity: lc211_setpoint
    direction: up
  then:
    quantity: lc211_output
    direction: down
  when:
  - controller: LC211
    mode: AUTO
  delay: immediate
  citations:
  - document: manual
    section: decanter
    excerpt: Raising LC211.SV makes LC211 lower its output at once; lowering it does the opposite.
- id: P28
  text: IF the fresh ethylene header pressure increases THEN the fresh C2H4 flow increases
  if:
    quantity: c2h4_header_pressure
    direction: up
  then:
    quantity: c2h4_flow
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: gas-loop
    excerpt: When the fresh ethylene header pressure rises, more ethylene passes PCV101 at once, and FI101
      shows it.
- id: P29
  text: IF PCV101 opens THEN the fresh C2H4 flow increases
  if:
    quantity: pcv101_position
    direction: up
  then:
    quantity: c2h4_flow
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: gas-loop
    excerpt: The fresh ethylene flow rises and falls with the opening of PCV101.
- id: P30
  text: IF the PC130 output increases THEN PCV101 opens
  if:
    quantity: pc130_output
    direction: up
  then:
    quantity: pcv101_position
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: gas-loop
    excerpt: PCV101 follows the PC130 output PC130.MV.
- id: P31
  text: IF the fresh C2H4 flow increases THEN the gas-loop pressure increases
  if:
    quantity: c2h4_flow
    direction: up
  then:
    quantity: loop_pressure
    direction: up
  delay: fast
  citations:
  - document: manual
    section: gas-loop
    excerpt: 'Luyben''s structure holds the gas-loop pressure with the fresh ethylene make-up: more make-up
      than the reactor consumes raises the pressure of the whole loop.'
- id: P32
  text: IF the gas-loop pressure increases THEN the PC130 reading increases
  if:
    quantity: loop_pressure
    direction: up
  then:
    quantity: pc130_reading
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: gas-loop
    excerpt: PC130.PV reads the gas-loop pressure at the absorber.
- id: P33
  text: IF the PC130 transmitter error increases THEN the PC130 reading increases
  if:
    quantity: pc130_error
    direction: up
  then:
    quantity: pc130_reading
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: gas-loop
    excerpt: A biased PC130 transmitter moves the reading without moving the pressure; PC130 then holds
      the wrong pressure.
- id: P34
  text: IF the PC130 transmitter error increases THEN the gas-loop pressure decreases
  if:
    quantity: pc130_error
    direction: up
  then:
    quantity: loop_pressure
    direction: down
  delay: fast
  citations:
  - document: manual
    section: gas-loop
    excerpt: Since PC130 holds its reading at the set point, a transmitter reading high by some amount
      leaves the true loop pressure low by that amount.
- id: P35
  text: IF the compressor head increases THEN the gas-loop pressure increases
  if:
    quantity: compressor_head
    direction: up
  then:
    quantity: loop_pressure
    direction: up
  delay: fast
  citations:
  - document: manual
    section: gas-loop
    excerpt: The compressor lifts the separator gas to the absorber; a compressor that loses head lowers
      the pressure PC130 reads.
- id: P36
  text: IF the fresh O2 flow increases THEN the gas-loop pressure increases
  if:
    quantity: o2_flow
    direction: up
  then:
    quantity: loop_pressure
    direction: up
  delay: fast
  citations:
  - document: manual
    section: oxygen
    excerpt: 'The fresh O2 is part of the gas fed to the loop: losing it lowers the loop pressure, and
      PC130 makes up with more ethylene.'
- id: P37
  text: IF the reactor temperature increases THEN the gas-loop pressure increases
  if:
    quantity: reactor_temperature
    direction: up
  then:
    quantity: loop_pressure
    direction: up
  delay: fast
  citations:
  - document: manual
    section: reactor
    excerpt: A hotter reactor sends hotter, larger gas volumes round the loop, and the loop pressure rises.
- id: P38
  text: IF the separator vapour carries more condensables THEN the gas-loop pressure increases
  if:
    quantity: sep_vapour
    direction: up
  then:
    quantity: loop_pressure
    direction: up
  delay: fast
  citations:
  - document: manual
    section: separator
    excerpt: When the separator runs warmer, more VAc, water and acid stay in its vapour, the compressor
      and absorber receive more gas and the loop pressure rises.
- id: P39
  text: IF the vaporizer raises more vapour THEN the gas-loop pressure increases
  if:
    quantity: vaporizer_vapour
    direction: up
  then:
    quantity: loop_pressure
    direction: up
  delay: fast
  citations:
  - document: manual
    section: vaporizer
    excerpt: More acid vapour from the vaporizer adds gas to the loop and raises its pressure.
- id: P40
  text: IF the column feed increases THEN the gas-loop pressure increases
  if:
    quantity: column_feed
    direction: up
  then:
    quantity: loop_pressure
    direction: up
  delay: fast
  citations:
  - document: manual
    section: absorber
    excerpt: The gas dissolved in the column feed is stripped off before the column and sent back to the
      loop, so a loss of column feed also lowers the loop pressure.
- id: P41
  text: IF the O2 supply increases THEN the fresh O2 flow increases
  if:
    quantity: o2_supply
    direction: up
  then:
    quantity: o2_flow
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: oxygen
    excerpt: FV102 delivers what AC140 asks only while the O2 supply header holds; when the supply is
      lost the flow falls whatever AC140 asks.
- id: P42
  text: IF the AC140 output increases THEN the fresh O2 flow increases
  if:
    quantity: ac140_output
    direction: up
  then:
    quantity: o2_flow
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: oxygen
    excerpt: The fresh O2 flow follows the AC140 output AC140.MV.
- id: P43
  text: IF the fresh O2 flow increases THEN the reactor-inlet O2 increases
  if:
    quantity: o2_flow
    direction: up
  then:
    quantity: reactor_o2
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: oxygen
    excerpt: Fresh O2 is added just before the reactor, so the reactor-inlet analyser AI140 sees a change
      of the O2 flow at once.
- id: P44
  text: IF the reactor-inlet O2 increases THEN the reaction rate increases
  if:
    quantity: reactor_o2
    direction: up
  then:
    quantity: reaction_rate
    direction: up
  delay: fast
  citations:
  - document: manual
    section: reactor
    excerpt: 'Both reactions need oxygen: less O2 at the reactor inlet slows them, and with no O2 they
      stop.'
- id: P45
  text: IF the reaction rate increases THEN the reactor-inlet O2 decreases
  if:
    quantity: reaction_rate
    direction: up
  then:
    quantity: reactor_o2
    direction: down
  delay: fast
  citations:
  - document: manual
    section: oxygen
    excerpt: The reactions consume O2, so a faster reaction lowers the O2 that returns to the reactor
      inlet and AC140 adds more.
- id: P46
  text: IF the reaction rate increases THEN the reactor temperature increases
  if:
    quantity: reaction_rate
    direction: up
  then:
    quantity: reactor_temperature
    direction: up
  delay: fast
  citations:
  - document: manual
    section: reactor
    excerpt: 'Both reactions are exothermic: a faster reaction heats the tubes and the reactor exit temperature
      rises.'
- id: P47
  text: IF the reactor temperature increases THEN the reaction rate increases
  if:
    quantity: reactor_temperature
    direction: up
  then:
    quantity: reaction_rate
    direction: up
  delay: fast
  citations:
  - document: manual
    section: reactor
    excerpt: The rates rise with temperature (Arrhenius), the combustion to CO2 faster than the VAc reaction.
- id: P48
  text: IF the TC140 output (shell temperature) increases THEN the reactor temperature increases
  if:
    quantity: tc140_output
    direction: up
  then:
    quantity: reactor_temperature
    direction: up
  delay: fast
  citations:
  - document: manual
    section: reactor
    excerpt: TC140 sets the shell-side (steam drum) temperature; a hotter shell removes less heat and
      the reactor exit temperature rises.
- id: P49
  text: IF the steam drum cooling increases THEN the reactor temperature decreases
  if:
    quantity: drum_cooling
    direction: up
  then:
    quantity: reactor_temperature
    direction: down
  delay: fast
  citations:
  - document: manual
    section: reactor
    excerpt: Heat is removed by generating steam on the shell side; if the drum removes less heat, for
      example when boiler feed water is short, the tubes heat up.
- id: P50
  text: IF the catalyst activity increases THEN the reaction rate increases
  if:
    quantity: catalyst_activity
    direction: up
  then:
    quantity: reaction_rate
    direction: up
  delay: fast
  citations:
  - document: manual
    section: reactor
    excerpt: The catalyst deactivates over the year, from activity 1.0 to about 0.8; a less active catalyst
      converts less at the same temperature.
- id: P51
  text: IF the gas-loop pressure increases THEN the reaction rate increases
  if:
    quantity: loop_pressure
    direction: up
  then:
    quantity: reaction_rate
    direction: up
  delay: fast
  citations:
  - document: manual
    section: reactor
    excerpt: The rates grow with the partial pressures of O2, ethylene and acid, so a higher loop pressure
      speeds both reactions.
- id: P52
  text: IF the reactor temperature increases THEN the peak tube temperature increases
  if:
    quantity: reactor_temperature
    direction: up
  then:
    quantity: peak_temperature
    direction: up
  delay: fast
  citations:
  - document: manual
    section: reactor
    excerpt: The peak tube temperature moves with the reactor exit temperature and must stay below 200
      degC.
- id: P53
  text: IF the separator cooling increases THEN the separator temperature decreases
  if:
    quantity: sep_cooling
    direction: up
  then:
    quantity: sep_temperature
    direction: down
  delay: fast
  citations:
  - document: manual
    section: separator
    excerpt: The reactor effluent is cooled with cooling water before the separator; less cooling water
      warms the separator.
- id: P54
  text: IF the TC160 output increases THEN the separator temperature increases
  if:
    quantity: tc160_output
    direction: up
  then:
    quantity: sep_temperature
    direction: up
  delay: fast
  citations:
  - document: manual
    section: separator
    excerpt: The separator flashes a few degrees above its jacket temperature TC160.MV.
- id: P55
  text: IF the reactor temperature increases THEN the separator temperature increases
  if:
    quantity: reactor_temperature
    direction: up
  then:
    quantity: sep_temperature
    direction: up
  delay: fast
  citations:
  - document: manual
    section: separator
    excerpt: A hotter reactor effluent reaches the separator through the FEHE and the cooler and warms
      it.
- id: P56
  text: IF the separator temperature increases THEN the separator vapour carries more condensables
  if:
    quantity: sep_temperature
    direction: up
  then:
    quantity: sep_vapour
    direction: up
  delay: fast
  citations:
  - document: manual
    section: separator
    excerpt: At a higher separator temperature less VAc and water condense.
- id: P57
  text: IF the separator temperature increases THEN the separator level decreases
  if:
    quantity: sep_temperature
    direction: up
  then:
    quantity: sep_level
    direction: down
  delay: fast
  citations:
  - document: manual
    section: separator
    excerpt: 'Less condensate means less liquid: a warmer separator loses level.'
- id: P58
  text: IF the LC160 output increases THEN LCV160 opens
  if:
    quantity: lc160_output
    direction: up
  then:
    quantity: lcv160_position
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: separator
    excerpt: LCV160 follows the LC160 output LC160.MV.
- id: P59
  text: IF LCV160 opens THEN more separator liquid leaves
  if:
    quantity: lcv160_position
    direction: up
  then:
    quantity: sep_liquid_out
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: separator
    excerpt: The separator liquid leaves through LCV160 to the column feed.
- id: P60
  text: IF more separator liquid leaves THEN the separator level decreases
  if:
    quantity: sep_liquid_out
    direction: up
  then:
    quantity: sep_level
    direction: down
  delay: fast
  citations:
  - document: manual
    section: separator
    excerpt: The separator level falls while more liquid leaves than condenses.
- id: P61
  text: IF more separator liquid leaves THEN the column feed increases
  if:
    quantity: sep_liquid_out
    direction: up
  then:
    quantity: column_feed
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: absorber
    excerpt: The separator liquid and the absorber base liquid together are the column feed.
- id: P62
  text: IF the column feed pump runs THEN the separator liquid flows out
  if:
    quantity: column_pump
    direction: up
  then:
    quantity: sep_liquid_out
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: absorber
    excerpt: The column feed pump moves both liquids; when it stops, they stay in the separator and the
      absorber base.
- id: P63
  text: IF the column feed pump runs THEN the absorber liquid flows out
  if:
    quantity: column_pump
    direction: up
  then:
    quantity: absorber_liquid_out
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: absorber
    excerpt: With the column feed pump stopped the absorber base liquid cannot leave either.
- id: P64
  text: IF the LC180 output increases THEN more absorber liquid leaves
  if:
    quantity: lc180_output
    direction: up
  then:
    quantity: absorber_liquid_out
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: absorber
    excerpt: The absorber base liquid leaves through LCV180, which follows LC180.MV.
- id: P65
  text: IF more absorber liquid leaves THEN the absorber level decreases
  if:
    quantity: absorber_liquid_out
    direction: up
  then:
    quantity: absorber_level
    direction: down
  delay: fast
  citations:
  - document: manual
    section: absorber
    excerpt: The absorber base level falls while more liquid leaves than the scrubbing collects.
- id: P66
  text: IF more absorber liquid leaves THEN the column feed increases
  if:
    quantity: absorber_liquid_out
    direction: up
  then:
    quantity: column_feed
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: absorber
    excerpt: The absorber base liquid joins the separator liquid in the column feed.
- id: P67
  text: IF the separator vapour carries more condensables THEN the absorber level increases
  if:
    quantity: sep_vapour
    direction: up
  then:
    quantity: absorber_level
    direction: up
  delay: fast
  citations:
  - document: manual
    section: absorber
    excerpt: The absorber recovers the VAc left in the separator gas, so more condensables in that gas
      fill the absorber base faster.
- id: P68
  text: IF the fresh C2H4 flow increases THEN the C2H6 fraction decreases
  if:
    quantity: c2h4_flow
    direction: up
  then:
    quantity: c2h6_fraction
    direction: down
  delay: fast
  citations:
  - document: manual
    section: gas-composition
    excerpt: More fresh ethylene dilutes the ethane in the gas recycle.
- id: P69
  text: IF the C2H6 in the fresh ethylene increases THEN the C2H6 fraction increases
  if:
    quantity: c2h6_impurity
    direction: up
  then:
    quantity: c2h6_fraction
    direction: up
  delay: slow
  citations:
  - document: manual
    section: gas-composition
    excerpt: Ethane enters with the fresh ethylene (normally 0.1 %) and builds up slowly in the loop until
      the purge removes as much as enters.
- id: P70
  text: IF the AC191 output (purge) increases THEN the C2H6 fraction decreases
  if:
    quantity: ac191_output
    direction: up
  then:
    quantity: c2h6_fraction
    direction: down
  delay: slow
  citations:
  - document: manual
    section: gas-composition
    excerpt: 'AC191 removes ethane by the purge: more purge lowers the ethane in the loop, slowly.'
- id: P71
  text: IF the reactor temperature increases THEN the CO2 fraction increases
  if:
    quantity: reactor_temperature
    direction: up
  then:
    quantity: co2_fraction
    direction: up
  delay: fast
  citations:
  - document: manual
    section: gas-composition
    excerpt: The combustion to CO2 is more sensitive to temperature than the VAc reaction, so a hotter
      reactor raises the CO2 in the loop.
- id: P72
  text: IF the AC190 output increases THEN the CO2 fraction decreases
  if:
    quantity: ac190_output
    direction: up
  then:
    quantity: co2_fraction
    direction: down
  delay: slow
  citations:
  - document: manual
    section: gas-composition
    excerpt: AC190 sends more gas through the CO2 removal system to lower the CO2.
- id: P73
  text: IF the liquid delivered per liquid asked increases THEN the liquid HAc to the vaporizer increases
  if:
    quantity: vaporizer_liquid_factor
    direction: up
  then:
    quantity: hac_liquid_flow
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: vaporizer
    excerpt: If LCV130 delivers more than FC130 asks, the flow FC130.PV shows rises at once.
- id: P74
  text: IF the FC130 output increases THEN the liquid HAc to the vaporizer increases
  if:
    quantity: fc130_output
    direction: up
  then:
    quantity: hac_liquid_flow
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: vaporizer
    excerpt: The liquid recycle to the vaporizer follows the FC130 output.
- id: P75
  text: IF the liquid HAc to the vaporizer increases THEN the vaporizer level increases
  if:
    quantity: hac_liquid_flow
    direction: up
  then:
    quantity: vaporizer_level
    direction: up
  delay: fast
  citations:
  - document: manual
    section: vaporizer
    excerpt: The vaporizer level rises while more liquid arrives than is evaporated.
- id: P76
  text: IF the LC130 output (heat duty) increases THEN the vaporizer level decreases
  if:
    quantity: lc130_output
    direction: up
  then:
    quantity: vaporizer_level
    direction: down
  delay: fast
  citations:
  - document: manual
    section: vaporizer
    excerpt: 'In Luyben''s structure the vaporizer level is held by the heat duty: more duty evaporates
      more acid and lowers the level.'
- id: P77
  text: IF the LC130 output (heat duty) increases THEN the vaporizer raises more vapour
  if:
    quantity: lc130_output
    direction: up
  then:
    quantity: vaporizer_vapour
    direction: up
  delay: fast
  citations:
  - document: manual
    section: vaporizer
    excerpt: More heat duty raises more acid vapour.
- id: P78
  text: IF the liquid HAc to the vaporizer increases THEN the vaporizer raises more vapour
  if:
    quantity: hac_liquid_flow
    direction: up
  then:
    quantity: vaporizer_vapour
    direction: up
  delay: fast
  citations:
  - document: manual
    section: vaporizer
    excerpt: Whatever acid the vaporizer takes in as liquid it sends on as vapour, once LC130 has matched
      the heat duty to it.
- id: P79
  text: IF the liquid HAc to the vaporizer increases THEN the HAc tank level decreases
  if:
    quantity: hac_liquid_flow
    direction: up
  then:
    quantity: hac_tank_level
    direction: down
  delay: fast
  citations:
  - document: manual
    section: hac-tank
    excerpt: The HAc tank feeds the vaporizer; more liquid to the vaporizer draws the tank down.
- id: P80
  text: IF the fresh HAc supply increases THEN the fresh HAc flow increases
  if:
    quantity: hac_supply
    direction: up
  then:
    quantity: fresh_hac_flow
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: hac-tank
    excerpt: LCV220 delivers the fresh acid LC220 asks only while the supply holds.
- id: P81
  text: IF the LC220 output increases THEN the fresh HAc flow increases
  if:
    quantity: lc220_output
    direction: up
  then:
    quantity: fresh_hac_flow
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: hac-tank
    excerpt: The fresh acid flow follows the LC220 output.
- id: P82
  text: IF the fresh HAc flow increases THEN the HAc tank level increases
  if:
    quantity: fresh_hac_flow
    direction: up
  then:
    quantity: hac_tank_level
    direction: up
  delay: fast
  citations:
  - document: manual
    section: hac-tank
    excerpt: Fresh acid fills the HAc tank.
- id: P83
  text: IF the LC200 output increases THEN the HAc tank level increases
  if:
    quantity: lc200_output
    direction: up
  then:
    quantity: hac_tank_level
    direction: up
  delay: fast
  citations:
  - document: manual
    section: hac-tank
    excerpt: The column bottoms return acid to the HAc tank.
- id: P84
  text: IF the column feed increases THEN the column base level increases
  if:
    quantity: column_feed
    direction: up
  then:
    quantity: column_level
    direction: up
  delay: fast
  citations:
  - document: manual
    section: column
    excerpt: The column base fills with the acid of the column feed.
- id: P85
  text: IF the LC200 output increases THEN the column base level decreases
  if:
    quantity: lc200_output
    direction: up
  then:
    quantity: column_level
    direction: down
  delay: fast
  citations:
  - document: manual
    section: column
    excerpt: LC200 draws the column base down through LCV200.
- id: P86
  text: IF the column feed increases THEN the water in the bottoms increases
  if:
    quantity: column_feed
    direction: up
  then:
    quantity: bottoms_h2o
    direction: up
  delay: fast
  citations:
  - document: manual
    section: column
    excerpt: The column feed brings the water the column must lift overhead; with less feed the bottoms
      dry out.
- id: P87
  text: IF the column feed increases THEN the HAc in the bottoms decreases
  if:
    quantity: column_feed
    direction: up
  then:
    quantity: bottoms_hac
    direction: down
  delay: fast
  citations:
  - document: manual
    section: column
    excerpt: When water and VAc leave the bottoms, what remains is richer in acid.
- id: P88
  text: IF the water in the bottoms increases THEN the AI200 water reading increases
  if:
    quantity: bottoms_h2o
    direction: up
  then:
    quantity: bottoms_h2o_reading
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: column
    excerpt: AI200 reads the water in the column bottoms every 10 minutes, with 10 minutes dead time.
- id: P89
  text: IF the bottom analyser error increases THEN the AI200 water reading increases
  if:
    quantity: ai200_error
    direction: up
  then:
    quantity: bottoms_h2o_reading
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: column
    excerpt: A failed bottom analyser reading 0 shows neither water nor acid in the bottoms.
- id: P90
  text: IF the bottom analyser error increases THEN the AI200 HAc reading increases
  if:
    quantity: ai200_error
    direction: up
  then:
    quantity: bottoms_hac
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: column
    excerpt: Water and acid read zero together only when the analyser itself has failed, since they make
      up nearly all of the bottoms.
- id: P91
  text: IF the AC200 output (reflux) increases THEN the water in the bottoms decreases
  if:
    quantity: ac200_output
    direction: up
  then:
    quantity: bottoms_h2o
    direction: down
  delay: slow
  citations:
  - document: manual
    section: column
    excerpt: More organic reflux carries the water overhead and dries the bottoms.
- id: P92
  text: IF the column feed increases THEN the decanter organic level increases
  if:
    quantity: column_feed
    direction: up
  then:
    quantity: decanter_level
    direction: up
  delay: fast
  citations:
  - document: manual
    section: decanter
    excerpt: The VAc of the column feed goes overhead into the decanter; less feed drains the organic
      layer.
- id: P93
  text: IF the decanter organic level increases THEN the LC211 reading increases
  if:
    quantity: decanter_level
    direction: up
  then:
    quantity: lc211_reading
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: decanter
    excerpt: LC211.PV reads the organic level of the decanter.
- id: P94
  text: IF the LC211 transmitter error increases THEN the LC211 reading increases
  if:
    quantity: lc211_error
    direction: up
  then:
    quantity: lc211_reading
    direction: up
  delay: immediate
  citations:
  - document: manual
    section: decanter
    excerpt: A failed LC211 transmitter shows a fixed level; LC211 acts on it and the real organic level
      drains or fills.
- id: P95
  text: IF the LC211 output increases THEN the decanter organic level decreases
  if:
    quantity: lc211_output
    direction: up
  then:
    quantity: decanter_level
    direction: down
  delay: fast
  citations:
  - document: manual
    section: decanter
    excerpt: The organic product leaves through LCV211; more product lowers the organic level.
malfunctions:
- id: mal03
  title: MAL03 Change C2H4 feed pressure
  description: The fresh ethylene header pressure upstream of PCV101 changes (90-120 %).
  root:
    quantity: c2h4_header_pressure
    direction: up
  both_directions: true
  prior: 1
  symptoms:
  - tag: FI101.PV
    direction: up
  - tag: PC130.PV
    direction: up
  - tag: PC130.MV
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: When the ethylene header pressure rises, FI101 jumps, the loop pressure climbs and PC130
      closes PCV101 slowly.
- id: pcv101_stuck
  title: PCV101 stuck
  description: PCV101 stays at a fixed opening and no longer follows PC130.
  root:
    quantity: pcv101_position
    direction: up
  both_directions: true
  prior: 3
  disables:
  - P30
  symptoms:
  - tag: FI101.PV
    direction: up
  - tag: PC130.PV
    direction: up
  - tag: PC130.MV
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: 'A stuck PCV101 no longer follows PC130.MV: the output falls while FI101 and the loop pressure
      stay high; only a field check of the valve position tells it from a header pressure change.'
- id: pc130_bias
  title: PC130 transmitter bias
  description: The gas-loop pressure transmitter reads off by a fixed amount.
  root:
    quantity: pc130_error
    direction: up
  both_directions: true
  prior: 3
  symptoms:
  - tag: PC130.PV
    direction: up
  - tag: PC130.MV
    direction: down
  - tag: FI101.PV
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: 'If PC130.PV reads high, PC130 closes PCV101: FI101 and PC130.MV fall and the true loop pressure
      falls below normal.'
- id: compressor_degradation
  title: Recycle compressor degradation
  description: The recycle compressor loses head.
  root:
    quantity: compressor_head
    direction: down
  both_directions: false
  prior: 2
  symptoms:
  - tag: PC130.PV
    direction: down
  - tag: PC130.MV
    direction: up
  - tag: FI101.PV
    direction: up
  citations:
  - document: manual
    section: malfunctions
    excerpt: A compressor that loses head lowers the loop pressure; PC130 opens PCV101 and FI101 rises.
- id: o2_feed_loss
  title: Loss of fresh O2 feed
  description: The fresh O2 supply is lost for some minutes.
  root:
    quantity: o2_supply
    direction: down
  both_directions: false
  prior: 1
  symptoms:
  - tag: AI140.O2
    direction: down
  - tag: AC140.MV
    direction: up
  - tag: TC140.PV
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: When the O2 supply is lost, AI140.O2 collapses, AC140 opens fully, the reactor cools and
      the plant must ride it out in hot recycle.
- id: catalyst_decay
  title: Catalyst activity decays
  description: The catalyst loses activity.
  root:
    quantity: catalyst_activity
    direction: down
  both_directions: false
  prior: 3
  symptoms:
  - tag: TC140.PV
    direction: down
  - tag: TC140.MV
    direction: up
  - tag: AC140.MV
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: As the catalyst decays the reactor exit temperature sags, TC140 raises the shell temperature
      and AC140 needs less O2.
- id: production_rate_change
  title: Production rate change by the reactor temperature
  description: TC140.SV is moved to change the production rate.
  root:
    quantity: tc140_setpoint
    direction: down
  both_directions: true
  prior: 1
  symptoms:
  - tag: TC140.SV
    direction: down
  - tag: TC140.MV
    direction: down
  - tag: TC140.PV
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: A change of TC140.SV moves the reactor temperature, the conversion and the O2 consumption;
      TC140.SV itself shows it.
- id: steam_drum_cooling_loss
  title: Reactor steam drum cooling loss
  description: The steam drum removes less heat.
  root:
    quantity: drum_cooling
    direction: down
  both_directions: false
  prior: 2
  symptoms:
  - tag: TC140.PV
    direction: up
  - tag: TC140.MV
    direction: down
  - tag: AC140.MV
    direction: up
  citations:
  - document: manual
    section: malfunctions
    excerpt: A steam drum that removes less heat lets the reactor exit temperature climb; TC140 lowers
      the shell temperature and AC140 adds O2 for the faster reaction.
- id: separator_cw_loss
  title: Cooling-water loss at the separator cooler
  description: Cooling water to the separator cooler falls.
  root:
    quantity: sep_cooling
    direction: down
  both_directions: false
  prior: 2
  symptoms:
  - tag: TC160.PV
    direction: up
  - tag: TC160.MV
    direction: up
  - tag: PC130.PV
    direction: up
  - tag: LC160.PV
    direction: down
  - tag: FI101.PV
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: 'A cooling-water loss warms the separator: TC160 and the loop pressure rise, the separator
      level falls, the absorber fills and PC130 cuts the ethylene make-up.'
- id: lcv160_stuck
  title: Separator level valve LCV160 stuck
  description: LCV160 sticks and no longer follows LC160.
  root:
    quantity: lcv160_position
    direction: down
  both_directions: true
  prior: 3
  disables:
  - P58
  symptoms:
  - tag: LC160.PV
    direction: up
  - tag: LC160.MV
    direction: up
  - tag: LC200.PV
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: A stuck LCV160 lets the separator level drift while LC160 moves its output without effect;
      the column feed, the column base and the decanter follow the wrong flow.
- id: column_feed_loss
  title: Loss of column feed
  description: The column feed pump stops for some minutes.
  root:
    quantity: column_pump
    direction: down
  both_directions: false
  prior: 1
  symptoms:
  - tag: LC160.PV
    direction: up
  - tag: LC180.PV
    direction: up
  - tag: LC200.PV
    direction: down
  - tag: LC211.PV
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: When the column feed pump stops, the separator and absorber bases fill while the column base,
      the decanter and the water in the bottoms fall.
- id: decanter_level_failure
  title: Decanter organic level instrument fails
  description: LC211.PV fails to a fixed reading.
  root:
    quantity: lc211_error
    direction: up
  both_directions: true
  prior: 3
  symptoms:
  - tag: LC211.PV
    direction: up
  - tag: LC211.MV
    direction: up
  holds:
  - LC211.PV
  citations:
  - document: manual
    section: malfunctions
    excerpt: A failed LC211 transmitter shows a level that does not move; LC211 opens or closes the organic
      product on it while nothing else in the plant has changed yet.
- id: hac_feed_loss
  title: Loss of fresh HAc feed
  description: The fresh acetic acid supply is lost for some minutes.
  root:
    quantity: hac_supply
    direction: down
  both_directions: false
  prior: 1
  symptoms:
  - tag: LC220.PV
    direction: down
  - tag: LC220.MV
    direction: up
  citations:
  - document: manual
    section: malfunctions
    excerpt: When the fresh acid supply is lost the HAc tank level falls and LC220 asks for more acid
      in vain.
- id: vaporizer_liquid_up
  title: Vaporizer liquid inlet +20 %
  description: LCV130 delivers more (or less) than FC130 asks.
  root:
    quantity: vaporizer_liquid_factor
    direction: up
  both_directions: true
  prior: 1
  symptoms:
  - tag: FC130.PV
    direction: up
  - tag: LC130.PV
    direction: up
  - tag: LC220.PV
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: If the liquid inlet to the vaporizer delivers more than FC130 asks, FC130.PV, the vaporizer
      level and its heat duty rise and the HAc tank is drawn down.
- id: c2h6_feed_step
  title: C2H6 impurity in the fresh C2H4 rises
  description: Ethane in the fresh ethylene rises from 0.1 %.
  root:
    quantity: c2h6_impurity
    direction: up
  both_directions: true
  prior: 1
  symptoms:
  - tag: AI190.C2H6
    direction: up
  citations:
  - document: manual
    section: malfunctions
    excerpt: A step of ethane in the fresh ethylene from 0.1 to 0.3 % shows as a slow rise of AI190.C2H6
      before AC191 raises the purge.
- id: analyser_bottoms_zero
  title: Column bottom analyser reads 0
  description: AI200 fails and reads 0.
  root:
    quantity: ai200_error
    direction: down
  both_directions: false
  prior: 3
  symptoms:
  - tag: AI200.H2O
    direction: down
  - tag: AI200.HAc
    direction: down
  citations:
  - document: manual
    section: malfunctions
    excerpt: If AI200 reads zero for both water and acid, the analyser has failed; AC200 must go to MAN
      before it cuts the reflux.
- id: analyser_bottoms_hold
  title: Column bottom analyser off line (holds)
  description: AI200 goes off line and holds its last value.
  root:
    quantity: ai200_hold_error
    direction: up
  both_directions: true
  prior: 3
  holds:
  - AI200.H2O
  - AI200.HAc
  citations:
  - document: manual
    section: malfunctions
    excerpt: 'A held bottom analyser shows no deviation while the plant is steady: check the analyser''s sample
      status or take a lab sample of the bottoms.'
  - document: manual
    section: frozen-readings
    excerpt: AI200.H2O and AI200.HAc frozen together mean that the bottom analyser AI200 is off line and holds.
- id: analyser_gas_hold
  title: Gas recycle analyser off line (holds)
  description: AI190 goes off line and holds its last value.
  root:
    quantity: ai190_error
    direction: up
  both_directions: true
  prior: 3
  holds:
  - AI190.CO2
  - AI190.C2H6
  citations:
  - document: manual
    section: malfunctions
    excerpt: 'A held gas recycle analyser shows no deviation while the plant is steady: check the analyser''s
      sample status or take a lab sample of the recycle gas.'
  - document: manual
    section: frozen-readings
    excerpt: AI190.CO2 and AI190.C2H6 frozen together mean that the gas recycle analyser AI190 is off line and holds.
- id: tc140_freeze
  title: Reactor exit temperature transmitter frozen
  description: TC140.PV freezes at its last value.
  root:
    quantity: tc140_error
    direction: up
  both_directions: true
  prior: 3
  holds:
  - TC140.PV
  citations:
  - document: manual
    section: malfunctions
    excerpt: 'A frozen TC140 transmitter shows no deviation while the reactor is steady: compare TC140.PV with
      a second thermocouple or a field reading of the reactor exit.'
  - document: manual
    section: frozen-readings
    excerpt: TC140.PV frozen means that the reactor exit temperature transmitter holds its last value.
actuators:
- element: PCV101
  quantity: pcv101_position
  tag: PC130.MV
  controller: PC130
  citations:
  - document: manual
    section: control-structure
    excerpt: A controller whose output is at the end of its range cannot act any further in that direction.
- element: LCV160
  quantity: lcv160_position
  tag: LC160.MV
  controller: LC160
  citations:
  - document: manual
    section: control-structure
    excerpt: A controller whose output is at the end of its range cannot act any further in that direction.
- element: O2-FEED
  quantity: o2_flow
  tag: AC140.MV
  controller: AC140
  citations:
  - document: manual
    section: control-structure
    excerpt: A controller whose output is at the end of its range cannot act any further in that direction.
constraints:
- tag: PC130.PV
  must_not: up
  citations:
  - document: manual
    section: constraints
    excerpt: The gas-loop pressure must stay below 140 psia, 0.864 MPaG (trip on PC130.PV and PC131.PV;
      alarm at 0.829 MPaG).
- tag: AI140.O2
  must_not: up
  citations:
  - document: manual
    section: constraints
    excerpt: The O2 must stay below 8 mol % anywhere in the gas loop (trip at 8 mol % on AI140.O2 and
      AI190.O2; AI140.O2 alarms at 7.8 mol %).
- tag: TI140.PEAK
  must_not: up
  citations:
  - document: manual
    section: constraints
    excerpt: The peak reactor tube temperature must stay below 200 degC.

# formants.praat -- F1 and F2 (Burg) at the middle of every vowel, before and after a change, as
# the relative change in percent. The phone tier is each TextGrid's last tier; the two grids have
# the same intervals (the output's at their new times).
#
#   praat --no-pref-files --run formants.praat IN.wav IN.TextGrid OUT.wav OUT.TextGrid 5000
#
# Output: tab-separated key/value lines on stdout.

form Formants before and after
	infile Input_file
	infile Input_textgrid
	infile Output_file
	infile Output_textgrid
	positive Maximum_formant_Hz 5000
endform

in = Read from file: input_file$
tgIn = Read from file: input_textgrid$
out = Read from file: output_file$
tgOut = Read from file: output_textgrid$
selectObject: in
formantIn = To Formant (burg): 0, 5, maximum_formant_Hz, 0.025, 50
selectObject: out
formantOut = To Formant (burg): 0, 5, maximum_formant_Hz, 0.025, 50

selectObject: tgIn
tierIn = Get number of tiers
n = Get number of intervals: tierIn
selectObject: tgOut
tierOut = Get number of tiers
nOut = Get number of intervals: tierOut
if n <> nOut
	exitScript: "The phone tiers differ: ", n, " intervals before, ", nOut, " after."
endif

errors = Create Table with column names: "errors", 0, "f1 f2"
vowels = 0
for i to n
	selectObject: tgIn
	label$ = Get label of interval: tierIn, i
	if index_regex (label$, "^(aa|ae|ah|ao|aw|ax|ay|eh|er|ey|ih|iy|ow|oy|uh|uw)[012]?$")
		a = Get start time of interval: tierIn, i
		b = Get end time of interval: tierIn, i
		selectObject: tgOut
		c = Get start time of interval: tierOut, i
		d = Get end time of interval: tierOut, i
		selectObject: formantIn
		f1 = Get value at time: 1, (a + b) / 2, "hertz", "linear"
		f2 = Get value at time: 2, (a + b) / 2, "hertz", "linear"
		selectObject: formantOut
		g1 = Get value at time: 1, (c + d) / 2, "hertz", "linear"
		g2 = Get value at time: 2, (c + d) / 2, "hertz", "linear"
		if f1 <> undefined and f2 <> undefined and g1 <> undefined and g2 <> undefined
			vowels += 1
			selectObject: errors
			Append row
			Set numeric value: vowels, "f1", 100 * abs (g1 / f1 - 1)
			Set numeric value: vowels, "f2", 100 * abs (g2 / f2 - 1)
			appendInfoLine: "vowel", tab$, label$, tab$, fixed$ (f1, 0), " ", fixed$ (f2, 0), " -> ", fixed$ (g1, 0), " ", fixed$ (g2, 0)
		endif
	endif
endfor
appendInfoLine: "vowels", tab$, vowels
if vowels > 0
	selectObject: errors
	f1median = Get quantile: "f1", 0.5
	f2median = Get quantile: "f2", 0.5
	f1max = Get maximum: "f1"
	f2max = Get maximum: "f2"
	appendInfoLine: "f1_error_pct_median_max", tab$, fixed$ (f1median, 1), " ", fixed$ (f1max, 1)
	appendInfoLine: "f2_error_pct_median_max", tab$, fixed$ (f2median, 1), " ", fixed$ (f2max, 1)
endif

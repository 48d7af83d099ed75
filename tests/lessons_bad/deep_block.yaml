# Regression: deep block nesting raised RecursionError
title: t
experiment:
  system: two_link_arm
  controllers:
    pd: {kind: pd}
a:
  b:
    c:
      d:
        e:
          f:
            g:
              h:
                i:
                  j:
                    k:
                      l:
                        m:
                          n:
                            o:
                              p:
                                q:
                                  r:
                                    s:
                                      t:
                                        u:
                                          v:
                                            w:
                                              x:
                                                y:
                                                  z:
                                                    aa:
                                                      ab:
                                                        ac:
                                                          ad:
                                                            ae:
                                                              af:
                                                                ag:
                                                                  ah:
                                                                    ai:
                                                                      aj:
                                                                        ak:
                                                                          al:
                                                                            am:
                                                                              an:
                                                                                x
